#!/usr/bin/env bash
# Replay a recorded bag with its original timing.
#   scripts/replay.sh BAG [ROS arguments, e.g. -p rate:=2.0 -p publish_clock:=true -r /a:=/b]
# Parameters and their defaults: config/bag.yaml (bag_play).
set -euo pipefail
[ $# -ge 1 ] || { echo "usage: $0 BAG [-p name:=value ...]" >&2; exit 2; }
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
# shellcheck disable=SC1091
source "$here/env.sh"
bag="$1"; shift
exec "$here/run_node.sh" fuzzypi_bag bag_play "$bag" \
  --ros-args --params-file "$FUZZYPI_ROOT/config/bag.yaml" "$@"
