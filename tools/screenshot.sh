#!/usr/bin/env bash
# Screenshot of rviz under a virtual screen.
#   tools/screenshot.sh OUT.png LAUNCH [launch args...]   e.g. sim.launch, analysis.launch
# Env: SCREENSHOT_WAIT (s before the first grab, 12), SCREENSHOT_TIMEOUT (s more to wait for
# the 3D view to show the scene: its colours, as test/ros/test_rviz.py counts them; 0), SCREENSHOT_THEN (command run once the launch is
# up, e.g. an analyzer selection; the grab waits for it).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
out=$(readlink -f "${1:?usage: screenshot.sh OUT.png LAUNCH [launch args]}")
launch_file=${2:-sim.launch}
shift $(( $# >= 2 ? 2 : 1 ))
# a display nobody uses (an earlier screenshot's Xvfb may still be going away)
n=$(( 90 + RANDOM % 50 ))
while [ -e /tmp/.X$n-lock ] || [ -e /tmp/.X11-unix/X$n ]; do n=$(( n + 1 )); done
display=:$n
port=$(( 20000 + RANDOM % 20000 ))
export ROS_MASTER_URI=http://localhost:$port
Xvfb "$display" -screen 0 1280x900x24 -nolisten tcp >/dev/null 2>&1 &
xvfb=$!
launch=
cleanup() {
  [ -n "$launch" ] && kill -INT "$launch" 2>/dev/null
  [ -n "$launch" ] && wait "$launch" 2>/dev/null
  kill "$xvfb" 2>/dev/null; wait "$xvfb" 2>/dev/null || true
}
trap cleanup EXIT
for _ in $(seq 50); do [ -e /tmp/.X11-unix/X$n ] && break; sleep 0.1; done
export DISPLAY=$display LIBGL_ALWAYS_SOFTWARE=1
log=${TMPDIR:-/tmp}/tams_pour_screenshot.log
# both writers append: a plain '>' descriptor would overwrite what SCREENSHOT_THEN adds
: >"$log"
"$root/env.sh" roslaunch -p "$port" tams_pour "$launch_file" rviz:=true "$@" >>"$log" 2>&1 &
launch=$!
if [ -n "${SCREENSHOT_THEN:-}" ]; then
  sleep 4
  timeout 90 "$root/env.sh" bash -c "$SCREENSHOT_THEN" >>"$log" 2>&1 \
    || echo "screenshot: '$SCREENSHOT_THEN' failed" | tee -a "$log" >&2
fi
sleep "${SCREENSHOT_WAIT:-12}"
# then grab until rviz's 3D view (its 1200x800 window at the screen's corner) shows the scene
# (over 200 colours), at most SCREENSHOT_TIMEOUT s more: a loaded host renders late (in the
# idle class beside the rostests, the cell's view was still blank after 12 s once)
deadline=$(( SECONDS + ${SCREENSHOT_TIMEOUT:-0} ))
while :; do
  import -display "$display" -window root "$out"
  colours=$(convert "$out" -crop 810x680+370+80 +repage -format %k info: 2>/dev/null || echo 0)
  [ "$colours" -gt 200 ] || [ $SECONDS -ge $deadline ] && break
  sleep 2
done
echo "screenshot: $out"
