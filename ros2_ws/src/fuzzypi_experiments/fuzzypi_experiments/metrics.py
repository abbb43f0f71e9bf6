"""What is measured on a run: Table 2's metric, the per-run summary, and the report's figures.

Pure numpy on ``RunSeries`` (recorded or batch): no plotting, no prose, no file access.
"""

from __future__ import annotations

import numpy as np

from fuzzypi_experiments.runs import AXES, AnalysisError, RunSeries, run_name


def mean_abs_deviation(series: RunSeries, start: float) -> dict[str, float]:
    """Table 2's metric: mean |desired - measured| per axis over samples with t >= start."""
    window = series.t >= start - 1e-9
    if not window.any():
        raise AnalysisError(
            f'{series.name}: no samples at or after {start} s '
            f'(the run ends at {series.t[-1]:.3f} s)'
        )
    dev = np.abs(series.desired[window] - series.measured[window]).mean(axis=0)
    return {axis: float(v) for axis, v in zip(AXES, dev, strict=True)}


def run_summary(run: RunSeries) -> dict:
    """One run's row of table2.json's ``runs``: its length, saturation and disturbance peaks."""
    return {
        'samples': len(run.t),
        'duration_s': float(run.t[-1]),
        'saturated_steps': int(run.saturated.any(axis=1).sum()),
        'max_abs_momentum_y': float(np.abs(run.momentum[:, 1]).max())
        if len(run.momentum)
        else None,
        'max_abs_pitch_deg': float(np.degrees(np.abs(run.pitch).max())) if len(run.pitch) else None,
    }


def control_period(run: RunSeries) -> float:
    """The run's control step [s]: the median spacing of its trajectory times."""
    return float(np.median(np.diff(run.t))) if len(run.t) > 1 else 0.0


def scheduled(run: RunSeries, axis: int) -> bool:
    """Whether the gains of ``axis`` change during the run (False: fixed gains)."""
    return bool(np.ptp(run.kp[:, axis]) > 0 or np.ptp(run.ki[:, axis]) > 0)


def largest_drop(values: np.ndarray, window: int) -> tuple[float, int]:
    """(largest ``values[k] - values[k + window]``, its k); (0.0, 0) for a short series."""
    drop = values[:-window] - values[window:]
    if not len(drop):
        return 0.0, 0
    k = int(np.argmax(drop))
    return float(drop[k]), k


def dominant_sets(run: RunSeries, axis: int, first: int, last: int) -> list[str]:
    """The momentum input's strongest fuzzy set at steps ``first..last``, repeats collapsed."""
    if run.momentum_membership is None or not run.set_names:
        return []
    strongest = np.argmax(run.momentum_membership[first : last + 1, axis], axis=1)
    names = [run.set_names[i] for i in strongest]
    return [n for i, n in enumerate(names) if i == 0 or n != names[i - 1]]


def torso_lean(run: RunSeries) -> float:
    """Peak-to-peak torso pitch during the run [rad]."""
    return float(np.ptp(run.pitch)) if len(run.pitch) else 0.0


def reach(run: RunSeries) -> float | None:
    """Largest distance of the end effector from the torso origin [m] (None: no torso pose)."""
    if run.torso_position is None:
        return None
    return float(np.linalg.norm(run.measured - run.torso_position, axis=1).max())


def percent_change(before: float, after: float) -> float:
    """(after - before) / before in %, NaN when ``before`` is not positive."""
    return (after - before) / before * 100.0 if before > 0 else float('nan')


def table2(
    runs: dict[str, RunSeries],
    conditions: list[str],
    controllers: list[str],
    metric_start: float,
    paper: dict,
) -> dict:
    """table2.json: ours per condition, controller and axis beside the paper's, and the runs."""
    table: dict = {
        'metric': f'mean |desired - measured| for t >= {metric_start} s [m]',
        'metric_start_s': metric_start,
        'ours': {},
        'paper': paper,
        'runs': {},
    }
    for condition in conditions:
        table['ours'][condition] = {}
        for controller in controllers:
            run = runs[run_name(condition, controller)]
            table['ours'][condition][controller] = mean_abs_deviation(run, metric_start)
            table['runs'][run.name] = run_summary(run)
    return table
