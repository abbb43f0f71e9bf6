#!/usr/bin/env bash
# Record a run to a rosbag2 MCAP bag; Ctrl-C (or SIGTERM) stops and finalises it.
#   scripts/record.sh [OUTPUT_FOLDER] [TOPIC ...]
# Default folder: bags/run_<UTC time> under the repository; no topics = every topic.
# More recorder parameters: config/bag.yaml, or RECORD_ARGS="-p compression:=zstd".
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
# shellcheck disable=SC1091
source "$here/env.sh"
out="${1:-$FUZZYPI_ROOT/bags/run_$(date -u +%Y%m%d_%H%M%S)}"
[ $# -gt 0 ] && shift
mkdir -p "$(dirname "$out")"
args=(--ros-args --params-file "$FUZZYPI_ROOT/config/bag.yaml" -p "output:=$out")
if [ $# -gt 0 ]; then
  list=$(printf "'%s'," "$@")
  args+=(-p "topics:=[${list%,}]")
fi
# shellcheck disable=SC2206
[ -n "${RECORD_ARGS:-}" ] && args+=(${RECORD_ARGS})
exec "$here/run_node.sh" fuzzypi_bag bag_record "${args[@]}"
