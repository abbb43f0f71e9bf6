"""Table 2 on the estimated torso state beside Table 2 on the truth, and the estimator's
accuracy against the sim's ground truth (table2.json's ``estimate``)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from fuzzypi_experiments.report.common import Deviations, lines, source_note
from fuzzypi_experiments.runs import AXES

ESTIMATE_GOAL = 5.0  # % by which Table 2 on the estimate may differ from Table 2 on the truth
NO_ESTIMATE: dict[str, Any] = {'ours': {}, 'accuracy': {}, 'change_percent': {}}


def verdict(largest_change: float, worst_rms_percent: float) -> str:
    """Whether Table 2 on the estimate stays within the goal, and if not what moves it."""
    if largest_change <= ESTIMATE_GOAL:
        return f'within the {ESTIMATE_GOAL:g} % goal.'
    return (
        f'beyond the {ESTIMATE_GOAL:g} % goal. The estimate differs from the truth by up to '
        f'{worst_rms_percent:.1f} % of the momentum range (RMS, table below), and the fuzzy rules '
        'turn that difference into different Kp/Ki, which move the arm differently from then on.'
    )


def accuracy_row(name: str, a: Mapping) -> str:
    """One run of ``paper_metrics.estimator_accuracy``."""
    rms = ' / '.join(f'{v:.2f}' for v in a['momentum_rms_percent'])
    span = ' / '.join(f'{v:.3f}' for v in a['momentum_range'])
    return (
        f'| {name} | {a["steps"]} | {a["position_max_mm"]:.4f} | '
        f'{a["orientation_max_deg"]:.1e} | {rms} | {span} |'
    )


def markdown(
    truth: Deviations,
    estimate: Mapping[str, Any] | None,
    conditions: Sequence[str],
    controllers: Sequence[str],
) -> str:
    """``truth``: Table 2 on the truth; ``estimate``: table2.json's ``estimate`` (None: no runs)."""
    estimate = estimate or NO_ESTIMATE
    found, change = estimate['ours'], estimate['change_percent']
    pairs = [(c, k) for c in conditions for k in controllers if k in found.get(c, {})]
    accuracy = [accuracy_row(name, a) for name, a in estimate['accuracy'].items()]
    if not pairs:
        return lines(
            '## Table 2 on the estimated torso state',
            '',
            accuracy,
            'No run on the estimated torso state was made (`run_experiment.sh '
            '--no-estimator`, or no `estimator.controllers` in the experiment file).',
        )
    rows = [
        f'| {axis.upper()} (m) | '
        + ' | '.join(
            f'{truth[c][k][axis]:.5f} / {found[c][k][axis]:.5f} ({change[c][k][axis]:+.2f} %)'
            for c, k in pairs
        )
        + ' |'
        for axis in AXES
    ]
    largest: float = estimate.get('largest_change_percent') or 0.0
    worst_rms: float = max(
        (max(a['momentum_rms_percent']) for a in estimate['accuracy'].values()), default=0
    )
    return lines(
        '## Table 2 on the estimated torso state',
        '',
        'The same reach as on a real robot: `sim_node` publishes only what a real humanoid driver '
        'does (`/joint_states`, `/imu/torso`, `/clock`; `torso_state: estimator`) and '
        "`estimator_node` makes `/torso/pose` and `/torso/angular_momentum` from them (the legs' "
        "kinematics anchored at the feet, the IMU's orientation and angular velocity: "
        '`fuzzypi_control/estimator.py`). Each cell: on the truth / on the estimate (change).',
        '',
        '| axis | ' + ' | '.join(f'{c} {k}' for c, k in pairs) + ' |',
        '| --- |' + ' --- |' * len(pairs),
        rows,
        '',
        f'- The largest change of a deviation is {largest:.3f} %: {verdict(largest, worst_rms)}',
        "- The estimate against the sim's ground truth (`/truth/torso/*` of the same runs), over "
        'every step:',
        '',
        '| run | steps | torso position error, max [mm] | orientation error, max [deg] '
        '| momentum RMS error x / y / z [% of range] | momentum range x / y / z [N m s] |',
        '| --- | --- | --- | --- | --- | --- |',
        accuracy,
        source_note(estimate),
    )
