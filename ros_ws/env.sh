# Source this file (bash or zsh) in a new shell to run the birotor nodes by hand:
#     source ros_ws/env.sh
# It uses a sourced apt install of ROS 2 Jazzy when there is one (ROS_DISTRO=jazzy), else the
# project's venv of PyPI Jazzy wheels (.venv, made by `make setup`), then overlays this
# workspace's install/. DDS discovery stays on this machine unless you chose otherwise.

if [ -n "${BASH_SOURCE:-}" ]; then
  _birotor_ws="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
else
  _birotor_ws="$(cd "$(dirname "$0")" && pwd)"
fi
_birotor_root="$(dirname "$_birotor_ws")"

if [ "${ROS_DISTRO:-}" = "jazzy" ] && [ -d /opt/ros/jazzy ]; then
  : # a real Jazzy is sourced: ros2cli, launch and rosbag2 are the real ones
elif [ -x "$_birotor_root/.venv/bin/python" ]; then
  export VIRTUAL_ENV="$_birotor_root/.venv"
  case ":$PATH:" in *":$VIRTUAL_ENV/bin:"*) ;; *) export PATH="$VIRTUAL_ENV/bin:$PATH" ;; esac
  # The venv holds the ROS packages of the wheels: the ament index must see them too
  # (docs/ros2_on_pip.md, fix 5).
  case ":${AMENT_PREFIX_PATH:-}:" in
    *":$VIRTUAL_ENV:"*) ;;
    *) export AMENT_PREFIX_PATH="$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}" ;;
  esac
  case ":${CMAKE_PREFIX_PATH:-}:" in
    *":$VIRTUAL_ENV:"*) ;;
    *) export CMAKE_PREFIX_PATH="$VIRTUAL_ENV${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}" ;;
  esac
  export ROS_DISTRO="${ROS_DISTRO:-jazzy}"
else
  echo "birotor: no ROS 2 Jazzy found: run 'make setup' first (or source /opt/ros/jazzy/setup.bash)" >&2
fi

if [ -f "$_birotor_ws/install/local_setup.sh" ]; then
  # local_setup.sh is POSIX; it adds this workspace's packages (paths, PYTHONPATH, libraries).
  # It reads unset variables, so `set -u` (make's shell, strict scripts) is lifted around it.
  case $- in *u*) _birotor_nounset=1; set +u ;; *) _birotor_nounset=0 ;; esac
  COLCON_CURRENT_PREFIX="$_birotor_ws/install" . "$_birotor_ws/install/local_setup.sh"
  [ "$_birotor_nounset" = 1 ] && set -u
  unset _birotor_nounset
else
  echo "birotor: $_birotor_ws/install is missing: run 'make setup' first" >&2
fi

# Loopback-only discovery unless the user chose otherwise.
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
# Faster participant announcements on loopback (the file says why), unless you set a profile.
export FASTRTPS_DEFAULT_PROFILES_FILE="${FASTRTPS_DEFAULT_PROFILES_FILE:-$_birotor_ws/config/fastdds_discovery.xml}"
export BIROTOR_ROOT="$_birotor_root"
unset _birotor_ws _birotor_root
