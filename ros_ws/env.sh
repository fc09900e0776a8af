# Source this file (bash):  . ros_ws/env.sh
# It activates the virtual environment, sources the colcon install, puts the wheel prefix back on
# AMENT_PREFIX_PATH (ENV.md) and keeps DDS discovery on localhost.
_exo_root="$(cd "$(dirname "${BASH_SOURCE[0]:-$0}")/.." && pwd)"
_exo_venv="${EXO_VENV:-$_exo_root/.venv}"
if [ ! -f "$_exo_root/ros_ws/install/setup.bash" ]; then
  echo "exo-stack: not set up yet, run ros_ws/setup.sh first" >&2
  return 1 2>/dev/null || exit 1
fi
export VIRTUAL_ENV="$_exo_venv"
export PATH="$_exo_venv/bin:$PATH"
export AMENT_PREFIX_PATH="${AMENT_PREFIX_PATH:-$_exo_venv}"
_exo_nounset=0; case $- in *u*) _exo_nounset=1; set +u;; esac   # setup.bash breaks under set -u (ENV.md)
. "$_exo_root/ros_ws/install/setup.bash"
[ "$_exo_nounset" = 1 ] && set -u
case ":$AMENT_PREFIX_PATH:" in *":$_exo_venv:"*) ;; *) export AMENT_PREFIX_PATH="$AMENT_PREFIX_PATH:$_exo_venv";; esac
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export EXO_ROOT="$_exo_root"
unset _exo_root _exo_venv _exo_nounset
