"""How the numbers were obtained: the runs, their conditions and controllers, the metric's
window, and what of the setup is ours rather than the paper's."""

from __future__ import annotations

from collections.abc import Mapping

from fuzzypi_experiments.paper_metrics import control_period
from fuzzypi_experiments.report.common import lines
from fuzzypi_experiments.runs import RunSeries


def markdown(
    runs: Mapping[str, RunSeries],
    run_summaries: Mapping[str, Mapping],
    experiment: Mapping,
    metric_start: float,
) -> str:
    """``runs``: the paper's runs; ``run_summaries``: table2.json's ``runs``; ``experiment``: the
    experiment file."""
    conditions, controllers = experiment['conditions'], experiment['controllers']
    n_runs = len(runs)
    step_ms = round(control_period(next(iter(runs.values()))) * 1000, 6)
    window_steps = sum(int((r.t >= metric_start - 1e-9).sum()) for r in runs.values())
    duration = max(r['duration_s'] for r in run_summaries.values())
    condition_lines = [
        f'  - condition `{c}`: payload {float(m):g} kg' for c, m in conditions.items()
    ]
    controller_lines = []
    for k, overrides in controllers.items():
        parameters = ', '.join(f'`{p}: {v}`' for p, v in (overrides or {}).items())
        controller_lines.append(f'  - controller `{k}`: fuzzy_pi_node {parameters}')
    return lines(
        '## How these numbers were obtained',
        '',
        f'- {n_runs} lockstep runs of the ROS 2 graph (`scripts/run_experiment.sh`), '
        f'{len(conditions)} conditions x {len(controllers)} controllers: `sim_node` (PyBullet), '
        '`ik_node`, `fuzzy_pi_node` and `bag_record`, each its own process, talking over DDS; '
        'each run recorded to `bags/<condition>_<controller>/`.',
        condition_lines,
        controller_lines,
        "- The paper's runs in this report are computed from those bags alone "
        "(`fuzzypi_experiments.analysis`; the tuned controllers' sections say where their runs "
        'came from): the '
        f'deviation is the mean over every {step_ms:g} ms control step with trajectory time >= '
        f'{metric_start:g} s of |desired - measured| per axis, from `/fuzzy_pi/state` '
        f'({window_steps} steps over the {n_runs} runs).',
        '- Lockstep makes the runs independent of machine load: two `make demo` runs give '
        'identical numbers, and the in-process batch runner gives the same ones bit for bit.',
        '- The plant is our PyBullet model of a THOR-RD-like humanoid (`urdf/`, its size and '
        "masses in `ros2_ws/src/fuzzypi_sim/README.md`), not the paper's Webots THOR-RD, and the "
        f'reach, {duration:g} s of it recorded per run, is our own (`config/trajectory.yaml`): the '
        "paper does not publish the trajectory's shape, its membership ranges or its output "
        'singletons (`config/fuzzy_rules.yaml` gives ours and why). Controller parameters only '
        'were chosen; the simulator was not tuned for either controller.',
    )
