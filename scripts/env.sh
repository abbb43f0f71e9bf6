# shellcheck shell=bash
# The one environment of fuzzypi. Every script, test and Makefile target sources it:
#   source scripts/env.sh
# It activates the project's virtual environment, makes the ROS 2 Jazzy wheels visible to
# CMake/ament (when no system ROS 2 is sourced), overlays the colcon workspace, and keeps
# DDS on this machine unless the user asked otherwise.

FUZZYPI_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export FUZZYPI_ROOT
export FUZZYPI_VENV="${FUZZYPI_VENV:-$FUZZYPI_ROOT/.venv}"

if [ -f "$FUZZYPI_VENV/bin/activate" ]; then
  # shellcheck disable=SC1091
  VIRTUAL_ENV_DISABLE_PROMPT=1 source "$FUZZYPI_VENV/bin/activate"
fi

# Without a system ROS 2 (apt), the ros-jazzy-* wheels live in the venv prefix, and CMake
# only finds rosidl's packages when both prefix paths name it.
if [ "${ROS_DISTRO:-}" != "jazzy" ] && [ -d "$FUZZYPI_VENV" ]; then
  case ":${AMENT_PREFIX_PATH:-}:" in
    *":$FUZZYPI_VENV:"*) ;;
    *) export AMENT_PREFIX_PATH="$FUZZYPI_VENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}" ;;
  esac
  case ":${CMAKE_PREFIX_PATH:-}:" in
    *":$FUZZYPI_VENV:"*) ;;
    *) export CMAKE_PREFIX_PATH="$FUZZYPI_VENV${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}" ;;
  esac
fi

if [ -f "$FUZZYPI_ROOT/ros2_ws/install/local_setup.bash" ]; then
  # colcon's setup files are not written for `set -u`.
  case $- in *u*) _fuzzypi_nounset=1; set +u ;; *) _fuzzypi_nounset=0 ;; esac
  # shellcheck disable=SC1091
  source "$FUZZYPI_ROOT/ros2_ws/install/local_setup.bash"
  [ "$_fuzzypi_nounset" = 1 ] && set -u
  unset _fuzzypi_nounset
fi

# DDS stays on loopback unless the user chose a range (e.g. SUBNET for a robot on a LAN).
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-42}"
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
# Fast DDS writes each sample in the publishing thread (rmw_fastrtps's default, ASYNCHRONOUS,
# hands it to a thread of its own: on a 2-CPU machine a wake-up more per message). Measured on
# one lockstep graph run of the reach, runs in turn on two 2-CPU machines: 16-23 s wall
# synchronous, 20-28 s asynchronous, ticks 154-300 Hz against 121-180 Hz; the bench's realtime
# configuration left 0.82 ms of a 2 ms step to all but the plant synchronous, 1.56 ms
# asynchronous.
export RMW_FASTRTPS_PUBLICATION_MODE="${RMW_FASTRTPS_PUBLICATION_MODE:-SYNCHRONOUS}"
# What ROS has no QoS for (the reliable writers' heartbeat period): config/fastdds.xml says why.
export FASTRTPS_DEFAULT_PROFILES_FILE="${FASTRTPS_DEFAULT_PROFILES_FILE:-$FUZZYPI_ROOT/config/fastdds.xml}"
# Logs go to the terminal; a file per process under ~/.ros is noise for a shell workflow.
export RCUTILS_COLORIZED_OUTPUT="${RCUTILS_COLORIZED_OUTPUT:-0}"
export PYTHONUNBUFFERED=1
