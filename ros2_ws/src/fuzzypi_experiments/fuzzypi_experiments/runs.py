"""One recorded run as arrays (``RunSeries``), read back from its bag and nothing else.

The per-step ``/fuzzy_pi/state`` carries the desired and measured end-effector position, the
command and the gains in force; ``/torso/angular_momentum`` and ``/imu/torso`` the disturbance;
``/torso/pose`` the torso origin. Stamps are paired as integer nanoseconds
(``fuzzypi_common.stamps``), the torso pitch is the project's one definition
(``fuzzypi_common.frames.torso_pitch``). ``fuzzypi_experiments.batch`` builds the same
``RunSeries`` in process, without a bag.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from itertools import chain
from operator import attrgetter
from pathlib import Path
from typing import Any

import numpy as np
from fuzzypi_common.frames import torso_pitch
from fuzzypi_common.stamps import header_ns, seconds

AXES = ('x', 'y', 'z')
# The run names of config/experiment.yaml's controllers that the figures and the report compare.
PI = 'pi'  # the paper's fixed-gain baseline
FUZZY_PI = 'fuzzy_pi'  # the paper's Fuzzy-PI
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
    set_names: tuple[str, ...] = ()  # the fuzzy sets, in membership order (NL ... PL)
    momentum_membership: np.ndarray | None = None  # (N, 3, sets) of the momentum input


def run_name(condition: str, controller: str) -> str:
    """``bags/<condition>_<controller>/``: the one naming rule of runs and their bags."""
    return f'{condition}_{controller}'


AXIS_FIELDS = ('desired', 'measured', 'command', 'kp', 'ki', 'saturated')  # of RunSeries
_axis_fields = attrgetter(*AXIS_FIELDS)


def axis_series(steps: Sequence[Any]) -> dict[str, np.ndarray]:
    """The (N, 3) per-axis fields of ``RunSeries`` from N steps whose ``axes`` carry them
    (``/fuzzy_pi/state`` messages of a bag, or the controller's ``ControlOutput`` in process).
    Every field of every step in one pass, as floats (``saturated``: 1.0 or 0.0, then bool)."""
    n = len(steps)
    flat = np.fromiter(
        chain.from_iterable(_axis_fields(a) for s in steps for a in s.axes),
        float,
        n * 3 * len(AXIS_FIELDS),
    ).reshape(n, 3, len(AXIS_FIELDS))
    fields = {f: np.ascontiguousarray(flat[:, :, i]) for i, f in enumerate(AXIS_FIELDS)}
    fields['saturated'] = fields['saturated'] != 0.0
    return fields


def load_run(bag_dir: Path) -> RunSeries:
    """Read one run's bag into arrays (the bag is the only source)."""
    from fuzzypi_bag.reader import BagReader

    with BagReader(bag_dir) as bag:
        states = [m.msg for m in bag.messages('/fuzzy_pi/state')]
        momenta = [m.msg for m in bag.messages('/torso/angular_momentum')]
        imus = [m.msg for m in bag.messages('/imu/torso')]
        torso = {header_ns(m.msg): m.msg.pose.position for m in bag.messages('/torso/pose')}
    if not states:
        raise AnalysisError(f'{bag_dir}: no /fuzzy_pi/state messages')
    t = np.array([s.trajectory_time for s in states])
    stamps = [header_ns(s) for s in states]

    def times(msgs) -> np.ndarray:
        return np.array([seconds(header_ns(m)) for m in msgs], dtype=float)

    q = np.array(
        [[m.orientation.x, m.orientation.y, m.orientation.z, m.orientation.w] for m in imus]
    ).reshape(-1, 4)
    return RunSeries(
        name=bag_dir.name,
        t=t,
        **axis_series(states),
        momentum_t=times(momenta),
        momentum=np.array([[m.vector.x, m.vector.y, m.vector.z] for m in momenta]).reshape(-1, 3),
        pitch_t=times(imus),
        pitch=torso_pitch(*q.T) if len(q) else np.zeros(0),
        t0=float(seconds(stamps[0]) - t[0]),
        torso_position=np.array([[torso[k].x, torso[k].y, torso[k].z] for k in stamps])
        if all(k in torso for k in stamps)
        else None,
        set_names=tuple(states[0].set_names),
        momentum_membership=np.array(
            [[list(a.momentum_membership) for a in s.axes] for s in states], dtype=float
        ),
    )


def load_runs(bags: Path, names: Iterable[str]) -> dict[str, RunSeries]:
    """The runs ``names`` from ``bags/<name>/``, in that order."""
    runs: dict[str, RunSeries] = {}
    for name in names:
        bag_dir = bags / name
        if not bag_dir.is_dir():
            raise AnalysisError(f'{bag_dir}: no such bag; run scripts/run_experiment.sh')
        runs[name] = load_run(bag_dir)
    return runs
