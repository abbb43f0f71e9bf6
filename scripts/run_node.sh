#!/usr/bin/env bash
# Start one fuzzypi node the same way on any machine:
#   scripts/run_node.sh <package> <executable> [node arguments, e.g. --ros-args --params-file F]
# With the ros2 CLI present (a system ROS 2 install) this is `ros2 run`; without it (the PyPI
# wheels) it runs the executable colcon installed where `ros2 run` would look for it.
set -euo pipefail
[ $# -ge 2 ] || { echo "usage: $0 <package> <executable> [args...]" >&2; exit 2; }
pkg="$1"; exe="$2"; shift 2
# shellcheck disable=SC1091
source "$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/env.sh"
if command -v ros2 >/dev/null 2>&1; then
  exec ros2 run "$pkg" "$exe" "$@"
fi
bin="$FUZZYPI_ROOT/ros2_ws/install/$pkg/lib/$pkg/$exe"
[ -x "$bin" ] || { echo "$0: no executable '$exe' in package '$pkg' ($bin); run 'make setup'" >&2; exit 2; }
exec "$bin" "$@"
