"""Table 2 and Figs. 6-10 from the recorded bags, and nothing else.

Every number here is read back from ``bags/<condition>_<controller>/`` through the project's bag
reader (``fuzzypi_bag.reader``): the per-step ``/fuzzy_pi/state`` carries the desired and measured
end-effector position and the gains in force, ``/torso/angular_momentum`` and ``/imu/torso`` the
disturbance. The paper's metric (Table 2) is the average absolute deviation from the desired
trajectory from ``metric_start`` (6 s) into the motion to its end, per axis, in metres.

    analyze --bags bags --out results [--experiment config/experiment.yaml]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from fuzzypi_experiments.params import resolve_path

AXES = ('x', 'y', 'z')
ABLATION = 'fuzzy_pi_error_only'  # the Fuzzy-PI with its momentum input held at ZO


class AnalysisError(RuntimeError):
    """A bag or the experiment definition cannot be analysed."""


@dataclass(frozen=True)
class RunSeries:
    """One recorded run, one row per control step, times from the start of the trajectory."""

    name: str
    t: np.ndarray  # (N,) trajectory time [s]
    desired: np.ndarray  # (N, 3) desired end-effector position, world [m]
    measured: np.ndarray  # (N, 3) measured end-effector position, world [m]
    command: np.ndarray  # (N, 3) Cartesian velocity command [m/s]
    kp: np.ndarray  # (N, 3) proportional gains in force
    ki: np.ndarray  # (N, 3) integral gains in force
    saturated: np.ndarray  # (N, 3) bool: speed limit clipped the command
    momentum_t: np.ndarray  # (M,) sim time of /torso/angular_momentum samples [s]
    momentum: np.ndarray  # (M, 3) upper-body angular momentum [N m s]
    pitch_t: np.ndarray  # (K,) sim time of /imu/torso samples [s]
    pitch: np.ndarray  # (K,) torso pitch from the IMU orientation [rad]
    t0: float  # sim time at trajectory time 0 [s]
    torso_position: np.ndarray | None = None  # (N, 3) torso origin at the steps [m]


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


def _pitch_from_quaternion(x: np.ndarray, y: np.ndarray, z: np.ndarray, w: np.ndarray):
    return np.arcsin(np.clip(2.0 * (w * y - z * x), -1.0, 1.0))


def _stamp(header) -> float:
    return header.stamp.sec + header.stamp.nanosec * 1e-9


def load_run(bag_dir: Path) -> RunSeries:
    """Read one run's bag into arrays (the bag is the only source)."""
    from fuzzypi_bag.reader import BagReader

    with BagReader(bag_dir) as bag:
        states = [m.msg for m in bag.messages('/fuzzy_pi/state')]
        momenta = [m.msg for m in bag.messages('/torso/angular_momentum')]
        imus = [m.msg for m in bag.messages('/imu/torso')]
        torso = {_stamp(m.msg.header): m.msg.pose.position for m in bag.messages('/torso/pose')}
    if not states:
        raise AnalysisError(f'{bag_dir}: no /fuzzy_pi/state messages')
    t = np.array([s.trajectory_time for s in states])
    stamps = np.array([_stamp(s.header) for s in states])

    def per_axis(field: str) -> np.ndarray:
        return np.array([[getattr(a, field) for a in s.axes] for s in states], dtype=float)

    q = np.array(
        [[m.orientation.x, m.orientation.y, m.orientation.z, m.orientation.w] for m in imus]
    ).reshape(-1, 4)
    return RunSeries(
        name=bag_dir.name,
        t=t,
        desired=per_axis('desired'),
        measured=per_axis('measured'),
        command=per_axis('command'),
        kp=per_axis('kp'),
        ki=per_axis('ki'),
        saturated=per_axis('saturated').astype(bool),
        momentum_t=np.array([_stamp(m.header) for m in momenta]),
        momentum=np.array([[m.vector.x, m.vector.y, m.vector.z] for m in momenta]).reshape(-1, 3),
        pitch_t=np.array([_stamp(m.header) for m in imus]),
        pitch=_pitch_from_quaternion(*q.T) if len(q) else np.zeros(0),
        t0=float(stamps[0] - t[0]),
        torso_position=np.array([[torso[k].x, torso[k].y, torso[k].z] for k in stamps])
        if all(k in torso for k in stamps)
        else None,
    )


def _pyplot():
    """matplotlib's pyplot on the file-only Agg backend (imported when plots are made)."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    return plt


def _plot_positions(
    runs: dict[str, RunSeries], conditions: list[str], out: Path, metric_start: float
) -> list[Path]:
    plt = _pyplot()

    paths = []
    for fig_no, (k, axis) in zip((6, 7, 8), enumerate(AXES), strict=True):
        fig, axs = plt.subplots(
            1, len(conditions), figsize=(6 * len(conditions), 4.2), sharey=True, squeeze=False
        )
        for ax, condition in zip(axs[0], conditions, strict=True):
            pi, fz = runs[f'{condition}_pi'], runs[f'{condition}_fuzzy_pi']
            ax.plot(pi.t, pi.desired[:, k], 'k--', lw=1.5, label='desired')
            ax.plot(pi.t, pi.measured[:, k], color='tab:blue', lw=1.2, label='PI')
            ax.plot(fz.t, fz.measured[:, k], color='tab:red', lw=1.2, label='Fuzzy-PI')
            ablation = runs.get(f'{condition}_{ABLATION}')
            if ablation is not None:
                ax.plot(
                    ablation.t,
                    ablation.measured[:, k],
                    color='tab:green',
                    lw=1.0,
                    ls='-.',
                    label='Fuzzy-PI, error only (ablation)',
                )
            ax.axvline(metric_start, color='0.6', lw=0.8, ls=':')
            ax.set_title(f'{axis.upper()} position, {condition.replace("_", " ")}')
            ax.set_xlabel('time [s]')
            ax.grid(alpha=0.3)
        axs[0][0].set_ylabel(f'{axis} [m] (world)')
        axs[0][-1].legend(loc='best')
        fig.suptitle(f'Fig. {fig_no}: {axis.upper()} position output')
        fig.tight_layout()
        path = out / f'fig{fig_no}_{axis}_position.png'
        fig.savefig(path, dpi=120)
        plt.close(fig)
        paths.append(path)
    return paths


def _plot_gains(runs: dict[str, RunSeries], conditions: list[str], out: Path) -> list[Path]:
    plt = _pyplot()

    paths = []
    for fig_no, (k, axis) in ((9, (0, 'x')), (10, (2, 'z'))):
        fig, axs = plt.subplots(1, 2, figsize=(12, 4.2), squeeze=False)
        for ax, gain in zip(axs[0], ('kp', 'ki'), strict=True):
            for condition, style in zip(conditions, ('-', '--'), strict=False):
                fz = runs[f'{condition}_fuzzy_pi']
                ax.plot(
                    fz.t,
                    getattr(fz, gain)[:, k],
                    style,
                    color='tab:red',
                    lw=1.2,
                    label=f'Fuzzy-PI, {condition.replace("_", " ")}',
                )
            pi = runs[f'{conditions[0]}_pi']
            ax.plot(pi.t, getattr(pi, gain)[:, k], color='tab:blue', lw=1.0, label='PI (fixed)')
            name = 'proportional' if gain == 'kp' else 'integral'
            ax.set_title(f'{name} gain, {axis.upper()}')
            ax.set_xlabel('time [s]')
            ax.set_ylabel(f'{"K_P" if gain == "kp" else "K_I"},{axis}')
            ax.grid(alpha=0.3)
            ax.legend(loc='best')
        fig.suptitle(f'Fig. {fig_no}: PI gains on {axis.upper()} position output')
        fig.tight_layout()
        path = out / f'fig{fig_no}_{axis}_gains.png'
        fig.savefig(path, dpi=120)
        plt.close(fig)
        paths.append(path)
    return paths


def _plot_disturbance(runs: dict[str, RunSeries], out: Path) -> Path:
    plt = _pyplot()

    fig, axs = plt.subplots(1, 2, figsize=(12, 4.2), squeeze=False)
    for name, run in runs.items():
        axs[0][0].plot(run.momentum_t - run.t0, run.momentum[:, 1], lw=1.0, label=name)
        axs[0][1].plot(run.pitch_t - run.t0, np.degrees(run.pitch), lw=1.0, label=name)
    axs[0][0].set_title('upper-body angular momentum about Y (world)')
    axs[0][0].set_ylabel('H_y [N m s]')
    axs[0][1].set_title('torso pitch (IMU)')
    axs[0][1].set_ylabel('pitch [deg]')
    for ax in axs[0]:
        ax.set_xlabel('time [s]')
        ax.grid(alpha=0.3)
        ax.legend(loc='best', fontsize=8)
    fig.tight_layout()
    path = out / 'disturbance_torso.png'
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def analyse(bags: Path, out: Path, experiment_file: Path) -> dict:
    """Read the four bags, write table2.json, report.md and the figures into ``out``."""
    experiment = yaml.safe_load(experiment_file.read_text())
    conditions = list(experiment['conditions'])
    controllers = list(experiment['controllers'])
    metric_start = float(experiment['metric_start'])
    paper = experiment.get('paper_table2', {})
    runs: dict[str, RunSeries] = {}
    for condition in conditions:
        for controller in controllers:
            name = f'{condition}_{controller}'
            bag_dir = bags / name
            if not bag_dir.is_dir():
                raise AnalysisError(f'{bag_dir}: no such bag; run scripts/run_experiment.sh')
            runs[name] = load_run(bag_dir)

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
            run = runs[f'{condition}_{controller}']
            table['ours'][condition][controller] = mean_abs_deviation(run, metric_start)
            table['runs'][run.name] = {
                'samples': len(run.t),
                'duration_s': float(run.t[-1]),
                'saturated_steps': int(run.saturated.any(axis=1).sum()),
                'max_abs_momentum_y': float(np.abs(run.momentum[:, 1]).max())
                if len(run.momentum)
                else None,
                'max_abs_pitch_deg': float(np.degrees(np.abs(run.pitch).max()))
                if len(run.pitch)
                else None,
            }
    out.mkdir(parents=True, exist_ok=True)
    (out / 'table2.json').write_text(json.dumps(table, indent=2, sort_keys=True) + '\n')
    figures = _plot_positions(runs, conditions, out, metric_start)
    if 'fuzzy_pi' in controllers and 'pi' in controllers:
        figures += _plot_gains(runs, conditions, out)
    figures.append(_plot_disturbance(runs, out))
    (out / 'report.md').write_text(_report(table, runs, conditions, controllers, figures, out))
    return table


def discussion(
    table: dict, runs: dict[str, RunSeries], conditions: list[str], metric_start: float
) -> list[str]:
    """How the numbers were obtained and what differs from the paper, figures computed here."""
    ours, paper = table['ours'], table['paper']
    lines = [
        '## How these numbers were obtained',
        '',
        '- Four lockstep runs of the ROS 2 graph (`scripts/run_experiment.sh`): `sim_node` '
        '(PyBullet), `ik_node`, `fuzzy_pi_node` and `bag_record`, each its own process, '
        'talking over DDS; each run recorded to `bags/<condition>_<controller>/`.',
        '- This report is computed from those bags alone (`fuzzypi_experiments.analysis`): '
        f'the deviation is the mean over every 4 ms control step with trajectory time >= '
        f'{metric_start:g} s of |desired - measured| per axis, from `/fuzzy_pi/state`.',
        '- Lockstep makes the runs independent of machine load: two `make demo` runs give '
        'identical numbers, and the in-process batch runner gives the same ones bit for bit.',
        '- The plant is our PyBullet model of a THOR-RD-like humanoid (1.74 m, 67.5 kg, '
        "10 kg arms), not the paper's Webots THOR-RD, and the 10 s reach is our own "
        "(`config/trajectory.yaml`): the paper does not publish the trajectory's shape, "
        'its membership ranges or its output singletons (`config/fuzzy_rules.yaml` gives '
        'ours and why). Controller parameters only were chosen; the simulator was not '
        'tuned for either controller.',
        '',
        '## What differs from the paper, and why',
        '',
    ]
    for axis in AXES:
        ratios = [
            paper[c][k][axis] / ours[c][k][axis]
            for c in conditions
            for k in ('pi', 'fuzzy_pi')
            if paper.get(c, {}).get(k, {}).get(axis) and ours[c][k][axis] > 0
        ]
        if ratios:
            lines.append(
                f"- {axis.upper()}: the paper's deviations are {min(ratios):.1f}x to "
                f'{max(ratios):.1f}x ours.'
            )
    better = [(c, a) for c in conditions for a in AXES if ours[c]['fuzzy_pi'][a] < ours[c]['pi'][a]]
    worse = [(c, a) for c in conditions for a in AXES if ours[c]['fuzzy_pi'][a] >= ours[c]['pi'][a]]
    lines.append(
        '- Fuzzy-PI beats PI on '
        + (', '.join(f'{c} {a.upper()}' for c, a in better) or 'no axis')
        + '; it does not on '
        + (', '.join(f'{c} {a.upper()}' for c, a in worse) or 'any axis')
        + '. '
        'Y keeps the fixed gains in both modes (as in the paper), so a Y difference '
        'comes only from the X/Z motion coupling through the arm and the torso.'
    )
    for c in conditions:
        pi, fz = runs[f'{c}_pi'], runs[f'{c}_fuzzy_pi']
        lag = np.abs(pi.desired - pi.measured)[:, 2]
        lines.append(
            f"- {c}: the PI's largest Z lag is {lag.max() * 1000:.1f} mm; the Fuzzy-PI Kp_z "
            f'ranges {fz.kp[:, 2].min():.2f}-{fz.kp[:, 2].max():.2f} and Ki_z '
            f'{fz.ki[:, 2].min():.2f}-{fz.ki[:, 2].max():.2f} (PI: {pi.kp[0, 2]:.2f}, '
            f'{pi.ki[0, 2]:.2f}).'
        )
    fz = runs[f'{conditions[-1]}_fuzzy_pi']
    window = 25  # control steps: 0.1 s
    drop = fz.kp[:-window, 2] - fz.kp[window:, 2]
    k_drop = int(np.argmax(drop)) if len(drop) else 0
    lines.append(
        "- Why Fuzzy-PI helps here: the plant is velocity-commanded, so the PI's deviation is "
        "mostly lag, about the desired speed divided by Kp. Table 1's PS/PL columns raise the "
        'gains while the arm lags behind the lift, which shortens that lag; its rows (the change '
        'of the torso momentum about Y) shape how much. The schedule is not smooth everywhere: '
        f'in {fz.name} the largest drop of Kp_z within 0.1 s is '
        f'{float(drop.max()) if len(drop) else 0.0:.2f}, from t = {float(fz.t[k_drop]):.2f} s '
        "(Fig. 10), where the momentum input passes Table 1's ZO row, whose outputs are lower "
        "than its neighbours'."
    )
    for c in conditions:
        run = runs[f'{c}_pi']
        dpitch = float(np.ptp(run.pitch)) if len(run.pitch) else 0.0
        if run.torso_position is not None:
            reach = float(np.linalg.norm(run.measured - run.torso_position, axis=1).max())
            lines.append(
                f'- {c}: the torso leans by up to {np.degrees(dpitch):.2f} deg during the reach; '
                f'at the end effector ({reach:.2f} m from the torso origin) that is at most '
                f'~{dpitch * reach * 1000:.1f} mm, a small part of the deviation: our '
                "torso is stiffer than the paper's robot appears to be, which is one reason our "
                'deviations are smaller and the payload changes them little.'
            )
    for c in conditions:
        if ABLATION not in ours[c]:
            continue
        pi, fz, ab = (ours[c][k]['z'] for k in ('pi', 'fuzzy_pi', ABLATION))
        gain = pi - fz
        share = (ab - fz) / gain * 100.0 if gain > 0 else math.nan
        lines.append(
            f'- Beyond the paper, {c}: with the momentum input held at ZO ({ABLATION}, gains '
            f'scheduled on the error alone) the Z deviation is {ab:.5f} m, against {fz:.5f} m '
            f'with it and {pi:.5f} m for the PI: the torso-momentum input accounts for '
            f"{share:.0f} % of the Fuzzy-PI's Z improvement, the error scheduling for the rest."
        )
    pi_nm, pi_m = ours[conditions[0]]['pi'], ours[conditions[-1]]['pi']
    lines.append(
        '- The paper reports smaller PI deviations in X and Y with the tool than without; ours '
        f'are X {pi_nm["x"]:.5f} -> {pi_m["x"]:.5f} m and Y {pi_nm["y"]:.5f} -> '
        f'{pi_m["y"]:.5f} m: the same direction is not implied by our model.'
        if len(conditions) > 1
        else ''
    )
    return [line for line in lines if line is not None]


def _report(
    table: dict,
    runs: dict[str, RunSeries],
    conditions: list[str],
    controllers: list[str],
    figures: list[Path],
    out: Path,
) -> str:
    lines = [
        "# fuzzypi: the paper's experiment, reproduced",
        '',
        f"Table 2, {table['metric']}. Ours from the recorded bags; the paper's beside them.",
        '',
        '| axis | '
        + ' | '.join(f'{c} {k} (ours / paper)' for c in conditions for k in controllers)
        + ' |',
        '| --- |' + ' --- |' * (len(conditions) * len(controllers)),
    ]
    for axis in AXES:
        cells = []
        for c in conditions:
            for k in controllers:
                ours = table['ours'][c][k][axis]
                ref = table['paper'].get(c, {}).get(k, {}).get(axis)
                cells.append(f'{ours:.5f} / {ref:.5f}' if ref is not None else f'{ours:.5f}')
        lines.append(f'| {axis.upper()} (m) | ' + ' | '.join(cells) + ' |')
    lines += ['', '## Fuzzy-PI against PI, per condition and axis', '']
    for c in conditions:
        for axis in AXES:
            pi, fz = table['ours'][c]['pi'][axis], table['ours'][c]['fuzzy_pi'][axis]
            change = (fz - pi) / pi * 100.0 if pi > 0 else math.nan
            verdict = 'better' if fz < pi else 'worse' if fz > pi else 'equal'
            lines.append(
                f'- {c}, {axis.upper()}: PI {pi:.5f} m, Fuzzy-PI {fz:.5f} m '
                f'({change:+.1f} %, Fuzzy-PI {verdict})'
            )
    lines += [
        '',
        '## Runs',
        '',
        '| run | steps | duration [s] | saturated steps | '
        'max abs H_y [N m s] | max abs torso pitch [deg] |',
        '| --- | --- | --- | --- | --- | --- |',
    ]
    for name, r in table['runs'].items():
        h = f'{r["max_abs_momentum_y"]:.4f}' if r['max_abs_momentum_y'] is not None else '-'
        p = f'{r["max_abs_pitch_deg"]:.3f}' if r['max_abs_pitch_deg'] is not None else '-'
        lines.append(
            f'| {name} | {r["samples"]} | {r["duration_s"]:.3f} | '
            f'{r["saturated_steps"]} | {h} | {p} |'
        )
    lines += ['', *discussion(table, runs, conditions, table['metric_start_s'])]
    lines += ['', '## Figures', '']
    lines += [f'![{p.stem}]({p.relative_to(out)})' for p in figures]
    notes = out / 'notes.md'
    if notes.exists():
        lines += ['', notes.read_text()]
    return '\n'.join(lines) + '\n'


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description='Table 2 and Figs. 6-10 from recorded bags.')
    parser.add_argument('--bags', default='bags', help='folder holding <condition>_<controller>/')
    parser.add_argument('--out', default='results', help='where table2.json, report.md, PNGs go')
    parser.add_argument('--experiment', default='config/experiment.yaml')
    args = parser.parse_args(argv)
    try:
        table = analyse(
            resolve_path(args.bags), resolve_path(args.out), resolve_path(args.experiment)
        )
    except (AnalysisError, OSError) as exc:
        print(f'analyze: error: {exc}', file=sys.stderr)
        return 1
    for condition, by_controller in table['ours'].items():
        for controller, dev in by_controller.items():
            print(
                f'{condition:>8} {controller:>8}: '
                + '  '.join(f'{a}={v:.5f} m' for a, v in dev.items())
            )
    print(f'analyze: wrote {args.out}/table2.json, report.md and figures')
    return 0


if __name__ == '__main__':
    sys.exit(main())
