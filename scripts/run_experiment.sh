#!/usr/bin/env bash
# The paper's experiment end to end (`make demo`): for each condition (no payload, 5 kg tool) and
# each controller (pi, fuzzy_pi, and the fuzzy_pi_error_only ablation), start every node as its own
# process with scripts/run_node.sh, record the run to bags/<condition>_<controller>/, stop
# everything cleanly when the reach ends, then analyse the bags into results/.
#
#   scripts/run_experiment.sh [--only <condition>_<controller>]... [--no-analysis] [--engine mujoco]
#       [--experiment config/experiment.yaml] [--bags bags] [--results results] [--duration S]
#       [--jobs N] [--no-tuned | --tuned-as-graph]
#
# The tuned and compensated cases (config/experiment.yaml `tuned`, `compensated`) run in process
# in the analysis (the batch: the graph's numbers, no bags) unless --tuned-as-graph makes them
# graph runs with bags; --no-tuned runs none.
# --jobs N runs N graphs at once (default: config/experiment.yaml's `jobs`, at most one per CPU),
# each in a DDS domain of its own; lockstep, so the numbers do not depend on it.
# Ctrl-C, or any node dying, stops the whole graph (every graph at work; SIGINT, then SIGTERM,
# then SIGKILL), leaves no process behind and keeps what was recorded.
# Node logs: bags/<run>/logs/<node>.log.
# All of it is the console script `run_experiment` of package fuzzypi_bringup
# (fuzzypi_bringup/run_experiment.py, processes by fuzzypi_bringup/supervisor.py).
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# Whether the caller chose a DDS domain is only known before env.sh gives ROS_DOMAIN_ID its
# default: without one, the runner takes domains of its own (supervisor.py lists the ranges).
own=()
if [ -z "${ROS_DOMAIN_ID:-}" ]; then own=(--own-domain); fi
# shellcheck disable=SC1091
source "$ROOT/scripts/env.sh"
exec "$ROOT/scripts/run_node.sh" fuzzypi_bringup run_experiment "${own[@]}" "$@"
