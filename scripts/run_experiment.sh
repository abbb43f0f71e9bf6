#!/usr/bin/env bash
# The paper's experiment end to end (`make demo`): for each condition (no payload, 5 kg tool) and
# each controller (pi, fuzzy_pi, and the fuzzy_pi_error_only ablation), start every node as its own process with scripts/run_node.sh
# (`ros2 run` where the ros2 CLI exists), record the run to bags/<condition>_<controller>/, stop
# everything cleanly when the reach ends, then analyse the bags into results/.
#
#   scripts/run_experiment.sh [--only <condition>_<controller>]... [--no-analysis]
#       [--experiment config/experiment.yaml] [--bags bags] [--results results] [--duration S]
#
# Ctrl-C, or any node dying, stops the whole graph (SIGINT, then SIGTERM, then SIGKILL), leaves no
# process behind and keeps what was recorded. Node logs: bags/<run>/logs/<node>.log.
set -uo pipefail
set -m  # each node in its own process group, with default signal dispositions

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# A domain of its own unless the caller chose one, so that no other graph on this machine
# (another run, a node started by hand) can answer our lockstep steps.
if [ -z "${ROS_DOMAIN_ID:-}" ]; then
  ROS_DOMAIN_ID=$((150 + $$ % 80)); export ROS_DOMAIN_ID
fi
# shellcheck disable=SC1091
source "$ROOT/scripts/env.sh"
echo "run_experiment: ROS_DOMAIN_ID=$ROS_DOMAIN_ID, ROS_AUTOMATIC_DISCOVERY_RANGE=$ROS_AUTOMATIC_DISCOVERY_RANGE"

# Paths given on the command line are the caller's, relative to where the caller stands.
only=(); analyse=1; DURATION=""
EXPERIMENT="$ROOT/config/experiment.yaml"; BAGS="$ROOT/bags"; RESULTS="$ROOT/results"
while [ $# -gt 0 ]; do
  case "$1" in
    --only) only+=("$2"); shift 2 ;;
    --no-analysis) analyse=0; shift ;;
    --experiment) EXPERIMENT="$(realpath -m "$2")"; shift 2 ;;
    --bags) BAGS="$(realpath -m "$2")"; shift 2 ;;
    --results) RESULTS="$(realpath -m "$2")"; shift 2 ;;
    --duration) DURATION="$2"; shift 2 ;;
    -h|--help) sed -n '2,14p' "$0"; exit 0 ;;
    *) echo "run_experiment: unknown argument '$1'" >&2; exit 2 ;;
  esac
done

experiment() {  # experiment <key>: print a value of config/experiment.yaml
  python -c 'import sys, yaml
d = yaml.safe_load(open(sys.argv[2]))
v = d[sys.argv[1]]
print("\n".join(f"{k}={x}" for k, x in v.items()) if isinstance(v, dict)
      else "\n".join(map(str, v)) if isinstance(v, list) else v)' "$1" "$EXPERIMENT"
}
controller_args() {  # controller_args <name>: its fuzzy_pi_node overrides as -p arguments
  python -c 'import sys, yaml
d = yaml.safe_load(open(sys.argv[2]))["controllers"][sys.argv[1]]
for k, v in d.items():
    print("-p"); print(f"fuzzy_pi_node:{k}:={v}")' "$1" "$EXPERIMENT"
}
cd "$ROOT"
[ -f "$EXPERIMENT" ] || { echo "run_experiment: no experiment file $EXPERIMENT" >&2; exit 2; }
[ -n "$DURATION" ] || DURATION="$(experiment duration)"
mapfile -t CONDITIONS < <(experiment conditions)
mapfile -t CONTROLLERS < <(experiment controllers | cut -d= -f1)
mapfile -t TOPICS < <(experiment record_topics)
STALL_TIMEOUT="${FUZZYPI_STALL_TIMEOUT:-60}"  # wall s without sim progress = a stuck graph

NAMES=(); PIDS=()
start_node() {  # start_node <name> <package> <executable> [args...]
  local name="$1"; shift
  scripts/run_node.sh "$@" >"$LOG_DIR/$name.log" 2>&1 &
  NAMES+=("$name"); PIDS+=("$!")
}

stop_pid() {  # stop_pid <pid>: SIGINT, then SIGTERM, then SIGKILL, to its process group
  local pid="$1" sig t
  for sig in INT TERM KILL; do
    kill -0 "$pid" 2>/dev/null || break
    kill -"$sig" -- "-$pid" 2>/dev/null || kill -"$sig" "$pid" 2>/dev/null
    for ((t = 0; t < 100; t++)); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
  done
  wait "$pid" 2>/dev/null
}

stop_graph() {  # controllers and driver first, the recorder last so it keeps everything sent
  local i
  for ((i = ${#PIDS[@]} - 1; i >= 0; i--)); do
    [ "${NAMES[$i]}" = recorder ] || stop_pid "${PIDS[$i]}"
  done
  for ((i = 0; i < ${#PIDS[@]}; i++)); do
    [ "${NAMES[$i]}" = recorder ] && stop_pid "${PIDS[$i]}"
  done
  NAMES=(); PIDS=()
}

interrupted=0
on_signal() { interrupted=1; echo; echo "run_experiment: interrupted, stopping the graph" >&2; }
trap on_signal INT TERM
trap stop_graph EXIT

progress_of() {  # last "sim_time=" figure the simulator logged
  grep -o 'sim_time=[0-9.]*' "$LOG_DIR/sim.log" 2>/dev/null | tail -1 | cut -d= -f2
}

run_one() {  # run_one <condition> <payload kg> <controller>; returns non-zero on failure
  local condition="$1" payload="$2" controller="$3"
  local run="${condition}_${controller}"
  local bag="$BAGS/$run"
  rm -rf "$bag"; mkdir -p "$BAGS/.logs/$run"
  LOG_DIR="$BAGS/.logs/$run"
  local topics; topics="[$(IFS=,; echo "${TOPICS[*]}")]"

  start_node recorder fuzzypi_bag bag_record --ros-args --params-file config/bag.yaml \
    -p bag_record:output:="$bag" -p bag_record:topics:="$topics"
  start_node ik fuzzypi_control ik_node --ros-args \
    --params-file config/robot.yaml --params-file config/ik.yaml
  local overrides; mapfile -t overrides < <(controller_args "$controller")
  start_node controller fuzzypi_control fuzzy_pi_node --ros-args \
    --params-file config/robot.yaml --params-file config/fuzzy_pi.yaml "${overrides[@]}"
  start_node sim fuzzypi_sim sim_node --ros-args \
    --params-file config/robot.yaml --params-file config/sim.yaml \
    -p sim_node:payload_mass:="$payload" -p sim_node:stop_after:="$DURATION" \
    -p sim_node:lockstep_min_subscribers:=2

  local sim_pid="${PIDS[-1]}" i last="" last_change=$SECONDS t failed=""
  while kill -0 "$sim_pid" 2>/dev/null; do
    for ((i = 0; i < ${#PIDS[@]}; i++)); do
      kill -0 "${PIDS[$i]}" 2>/dev/null || failed="${NAMES[$i]} exited early"
    done
    [ "$interrupted" = 1 ] && failed="interrupted"
    t="$(progress_of)"
    if [ "$t" != "$last" ]; then last="$t"; last_change=$SECONDS; fi
    if ((SECONDS - last_change > STALL_TIMEOUT)); then
      failed="no simulation progress for ${STALL_TIMEOUT} s"
    fi
    [ -n "$failed" ] && break
    printf '\r[%s] sim time %5.2f / %s s' "$run" "${t:-0}" "$DURATION"
    sleep 0.5
  done
  local sim_rc=0
  if [ -z "$failed" ]; then
    wait "$sim_pid"; sim_rc=$?
    [ "$sim_rc" = 0 ] || failed="sim exited with code $sim_rc"
  fi
  stop_graph
  mv "$LOG_DIR" "$bag/logs" 2>/dev/null || true
  if [ -n "$failed" ]; then
    printf '\n[%s] FAILED: %s (logs: %s/logs)\n' "$run" "$failed" "$bag" >&2
    return 1
  fi
  printf '\r[%s] done: %s s of sim time recorded to %s\n' "$run" "$DURATION" "$bag"
}

start=$SECONDS; status=0
for entry in "${CONDITIONS[@]}"; do
  condition="${entry%%=*}"; payload="${entry#*=}"
  for controller in "${CONTROLLERS[@]}"; do
    run="${condition}_${controller}"
    if [ ${#only[@]} -gt 0 ] && [[ ! " ${only[*]} " == *" $run "* ]]; then continue; fi
    run_one "$condition" "$payload" "$controller" || { status=1; break 2; }
  done
done
rmdir "$BAGS/.logs" 2>/dev/null || true
echo "run_experiment: graph runs took $((SECONDS - start)) s"
[ "$interrupted" = 0 ] || exit 130
[ "$status" = 0 ] || exit "$status"

if [ "$analyse" = 1 ]; then
  scripts/run_node.sh fuzzypi_experiments analyze --bags "$BAGS" --out "$RESULTS" \
    --experiment "$EXPERIMENT" || exit 1
fi
