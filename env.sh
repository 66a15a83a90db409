#!/usr/bin/env bash
# Run a command inside the built workspace: ./env.sh rosrun tams_pour <tool> --help
root=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
if [ ! -f "$root/.ws/devel/setup.bash" ]; then
  echo "env.sh: the workspace is not built; run 'make build' first" >&2
  exit 1
fi
# catkin's setup scripts parse the caller's arguments (--help, -h, --extend): source them with
# none, and give the command its own back afterwards
args=("$@")
set --
# shellcheck disable=SC1091
source "$root/.venv/bin/activate"
# shellcheck disable=SC1091
source "$root/.ws/devel/setup.bash"
set -- "${args[@]}"
export ROS_HOME=${ROS_HOME:-$root/.ws/ros_home}
export ROS_HOSTNAME=${ROS_HOSTNAME:-localhost}
export ROS_MASTER_URI=${ROS_MASTER_URI:-http://localhost:11311}
export MPLBACKEND=${MPLBACKEND:-Agg}
export PYTHONDONTWRITEBYTECODE=1
[ $# -gt 0 ] || { echo "usage: ./env.sh COMMAND [ARGS...]" >&2; exit 2; }
exec "$@"
