"""The paper's Figs. 6-10 and the torso disturbance, as PNGs, from ``RunSeries``.

Figs. 6-8: X, Y, Z position, desired vs PI vs Fuzzy-PI (and the ablation), one panel per
condition. Figs. 9-10: the X and Z gains over time. ``disturbance_torso.png``: the torso's
angular momentum and pitch, every run.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fuzzypi_experiments.runs import ABLATION, AXES, FUZZY_PI, PI, RunSeries, run_name

POSITION_FIGURES = ((6, 'x'), (7, 'y'), (8, 'z'))  # (paper's figure number, axis)
GAIN_FIGURES = ((9, 'x'), (10, 'z'))
DPI = 120


def _pyplot():
    """matplotlib's pyplot on the file-only Agg backend (imported when plots are made)."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    return plt


def _save(plt, fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def plot_positions(
    runs: dict[str, RunSeries], conditions: list[str], out: Path, metric_start: float
) -> list[Path]:
    """Figs. 6-8, ``fig<N>_<axis>_position.png``."""
    plt = _pyplot()

    paths = []
    for fig_no, axis in POSITION_FIGURES:
        k = AXES.index(axis)
        fig, axs = plt.subplots(
            1, len(conditions), figsize=(6 * len(conditions), 4.2), sharey=True, squeeze=False
        )
        for ax, condition in zip(axs[0], conditions, strict=True):
            pi, fz = runs[run_name(condition, PI)], runs[run_name(condition, FUZZY_PI)]
            ax.plot(pi.t, pi.desired[:, k], 'k--', lw=1.5, label='desired')
            ax.plot(pi.t, pi.measured[:, k], color='tab:blue', lw=1.2, label='PI')
            ax.plot(fz.t, fz.measured[:, k], color='tab:red', lw=1.2, label='Fuzzy-PI')
            ablation = runs.get(run_name(condition, ABLATION))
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
        paths.append(_save(plt, fig, out / f'fig{fig_no}_{axis}_position.png'))
    return paths


def plot_gains(runs: dict[str, RunSeries], conditions: list[str], out: Path) -> list[Path]:
    """Figs. 9-10, ``fig<N>_<axis>_gains.png``: Kp and Ki of the Fuzzy-PI beside the PI's."""
    plt = _pyplot()

    paths = []
    for fig_no, axis in GAIN_FIGURES:
        k = AXES.index(axis)
        fig, axs = plt.subplots(1, 2, figsize=(12, 4.2), squeeze=False)
        for ax, gain in zip(axs[0], ('kp', 'ki'), strict=True):
            for condition, style in zip(conditions, ('-', '--'), strict=False):
                fz = runs[run_name(condition, FUZZY_PI)]
                ax.plot(
                    fz.t,
                    getattr(fz, gain)[:, k],
                    style,
                    color='tab:red',
                    lw=1.2,
                    label=f'Fuzzy-PI, {condition.replace("_", " ")}',
                )
            pi = runs[run_name(conditions[0], PI)]
            ax.plot(pi.t, getattr(pi, gain)[:, k], color='tab:blue', lw=1.0, label='PI (fixed)')
            name = 'proportional' if gain == 'kp' else 'integral'
            ax.set_title(f'{name} gain, {axis.upper()}')
            ax.set_xlabel('time [s]')
            ax.set_ylabel(f'{"K_P" if gain == "kp" else "K_I"},{axis}')
            ax.grid(alpha=0.3)
            ax.legend(loc='best')
        fig.suptitle(f'Fig. {fig_no}: PI gains on {axis.upper()} position output')
        paths.append(_save(plt, fig, out / f'fig{fig_no}_{axis}_gains.png'))
    return paths


def plot_disturbance(runs: dict[str, RunSeries], out: Path) -> Path:
    """``disturbance_torso.png``: momentum about Y and torso pitch of every run."""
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
    return _save(plt, fig, out / 'disturbance_torso.png')


def write_figures(
    runs: dict[str, RunSeries],
    conditions: list[str],
    controllers: list[str],
    out: Path,
    metric_start: float,
) -> list[Path]:
    """Every figure into ``out``, in the report's order; the gains need both PI and Fuzzy-PI."""
    figures = plot_positions(runs, conditions, out, metric_start)
    if FUZZY_PI in controllers and PI in controllers:
        figures += plot_gains(runs, conditions, out)
    figures.append(plot_disturbance(runs, out))
    return figures
