#!/usr/bin/env bash
# Catkin workspace in .ws/ whose src/ links to the repository (and to the bundled
# message-only driver packages of compat/ the system does not have).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
ws=$root/.ws
# .ws/src/tams_pour mirrors the repository entry by entry (a link to the root itself would
# put .ws inside the package and send rosrun's file search round a loop).
pkg=$ws/src/tams_pour
[ -L "$pkg" ] && rm "$pkg"
mkdir -p "$pkg"
find "$pkg" -maxdepth 1 -type l -delete
for entry in "$root"/*; do
  ln -sfn "$entry" "$pkg/$(basename "$entry")"
done
mkdir -p "$root/.cache"                      # demo data (git-ignored), seen by $(find tams_pour)
ln -sfn "$root/.cache" "$pkg/.cache"

# the driver message packages Debian lacks (compat/: control_msgs, ur_dashboard_msgs, ...):
# the system's where it has one (a robot PC with the real drivers), else ours
from_compat=()
prefixes=${CMAKE_PREFIX_PATH:-}
for dir in "$root"/compat/*/; do
  name=$(basename "$dir")
  have=no
  for prefix in ${prefixes//:/ } /usr /opt/ros/*; do
    case "$prefix" in "$ws"/*) continue ;; esac      # our own devel space does not count
    [ -f "$prefix/share/$name/package.xml" ] && have=yes
  done
  if [ $have = yes ]; then
    rm -f "$ws/src/$name"
  else
    ln -sfn "$root/compat/$name" "$ws/src/$name"
    from_compat+=("$name")
  fi
done

cd "$ws"
# shellcheck disable=SC1091
source "$root/.venv/bin/activate"
export ROS_HOME=$ws/ros_home
log=$ws/build.log
if ! catkin_make -DPYTHON_EXECUTABLE="$root/.venv/bin/python3" -DCATKIN_ENABLE_TESTING=ON \
     -DCMAKE_BUILD_TYPE=Release -j2 >"$log" 2>&1; then
  tail -40 "$log"
  echo "build: catkin_make failed (whole log: $log)"
  exit 1
fi
echo "build: ok (from compat/: ${from_compat[*]:-none})"
# the planner's numba kernels: compiled once here (about half a minute), not in the first plan
"$root/env.sh" python3 -m tams_pour.warm_up
