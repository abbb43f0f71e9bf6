"""The metrics of every run: tracking, balance, smoothness, effort, limits and fall (pure numpy).

One definition, whatever the run came from. A run is two series: the controller's side
(:class:`~fuzzypi_experiments.runs.RunSeries`: desired and measured end-effector position, gains,
saturation, torso momentum and pitch) and the driver's side (:class:`PlantSeries`: the arm's
joint positions and torques as ``/joint_states`` carries them, the commands on
``/arm_controller/commands``, the torso pose, the centre of pressure and the support polygon).
The batch runner (:mod:`fuzzypi_experiments.batch`) builds both in process; from a recorded bag
:func:`~fuzzypi_experiments.runs.load_run` and :func:`plant_series_from_bag` read them, and
:func:`run_metrics` gives the same numbers from either (``tests/test_run_metrics.py``).

What :func:`run_metrics` measures (units in :data:`COLUMNS`):

* tracking, per axis: mean, RMS and maximum of |desired - measured| over the metric window
  (``window``, trajectory time, both ends included: Table 2's mean from 6 s is ``err_x_mean``)
  and over the whole run (``*_all``);
* balance: peak |H_y| (the upper body's pitch momentum, eq. 15's input), peak |torso pitch|, and
  the smallest margin of the centre of pressure to the edge of the support polygon (positive
  inside; the polygon is the hull of the soles of the feet carrying weight, the centre of
  pressure the mean of the ground contacts weighted by their normal forces) and when;
* smoothness: RMS joint acceleration and jerk of the commanded arm velocities (first and second
  differences over the control period, all arm joints pooled);
* effort: RMS arm joint torque (the torque applied in the last physics step of each period);
* the steps whose Cartesian command the speed limit clipped, the commands beyond a joint's
  velocity limit (the driver clamps them), the smallest joint-limit margin of the arm and its
  joint;
* fall: whether the torso left the standing range (tilt above ``fall_tilt`` or its origin below
  ``fall_height``, the simulator's own rule) and the first time it did.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from fuzzypi_common.stamps import header_ns, seconds

from fuzzypi_experiments.runs import AXES, AnalysisError, RunSeries

FALL_TILT = 0.6  # [rad] fuzzypi_sim.config.WorldConfig.fall_tilt
FALL_HEIGHT = 0.6  # [m] WorldConfig.fall_height

# Every metric of a row: name -> unit and meaning (the JSON carries it beside the rows).
COLUMNS: dict[str, str] = {
    **{
        f'err_{a}_{stat}{span}': f'm, {what} |desired - measured| {a.upper()}, {where}'
        for span, where in (('', 'metric window'), ('_all', 'whole run'))
        for a in AXES
        for stat, what in (('mean', 'mean'), ('rms', 'RMS'), ('max', 'largest'))
    },
    'peak_momentum_y': 'N m s, largest |H_y| of the upper body about the torso',
    'peak_pitch_deg': 'deg, largest |torso pitch|',
    'min_cop_margin': 'm, smallest distance of the centre of pressure inside the support polygon',
    'min_cop_margin_t': 's, sim time of that smallest margin',
    'rms_joint_accel': "rad/s^2, RMS of the commanded arm velocities' first difference / dt",
    'rms_joint_jerk': 'rad/s^3, RMS of their second difference / dt^2',
    'rms_arm_torque': 'N m, RMS arm joint torque',
    'saturated_steps': 'steps whose Cartesian command the speed limit clipped',
    'clamped_commands': "commands beyond a joint's velocity limit (clamped by the driver)",
    'min_joint_limit_margin': 'rad, smallest distance of an arm joint to its position limit',
    'min_joint_limit_joint': 'the joint of that smallest margin',
    'fell': 'true if the robot fell',
    'fall_t': 's, sim time of the fall (empty: no fall)',
}


@dataclass(frozen=True)
class ArmLimits:
    """The arm's joint limits from the URDF, ``arm_joints`` order."""

    joints: tuple[str, ...]
    lower: np.ndarray  # [rad]
    upper: np.ndarray  # [rad]
    velocity: np.ndarray  # [rad/s]


def arm_limits(urdf_text: str, arm_joints: Sequence[str]) -> ArmLimits:
    """The position and velocity limits of ``arm_joints`` in a URDF."""
    joints = {j.get('name'): j for j in ET.fromstring(urdf_text).iter('joint')}
    rows = []
    for name in arm_joints:
        limit = joints[name].find('limit') if name in joints else None
        if limit is None:
            raise AnalysisError(f'arm joint {name!r}: no <limit> in the URDF')
        rows.append([float(limit.get(k)) for k in ('lower', 'upper', 'velocity')])
    lower, upper, velocity = np.array(rows, dtype=float).T
    return ArmLimits(tuple(arm_joints), lower, upper, velocity)


@dataclass(frozen=True)
class PlantSeries:
    """The driver's side of a run, one row per published state (commands: one per answer)."""

    stamps: np.ndarray  # (N,) sim time of the states [s]
    positions: np.ndarray  # (N, 7) arm joint positions as published [rad]
    efforts: np.ndarray  # (N, 7) arm joint torques [N m]
    commands: np.ndarray  # (M, 7) /arm_controller/commands, in order [rad/s]
    torso_position: np.ndarray  # (N, 3) world [m]
    torso_orientation: np.ndarray  # (N, 4) quaternion x, y, z, w
    cop: np.ndarray | None = None  # (N, 3) centre of pressure, world [m]
    support: tuple[np.ndarray, ...] | None = None  # N polygons (K, 2), world x-y [m]
    ee_position: np.ndarray | None = None  # (N, 3) the hand's true world position [m] (batch)


def polygon_margin(point: Sequence[float], polygon: np.ndarray) -> float:
    """Signed distance [m] of a 2-D point to the edge of a convex counter-clockwise polygon:
    positive inside, negative outside, NaN for fewer than 3 vertices or a NaN point."""
    p = np.asarray(point, dtype=float)[:2]
    poly = np.asarray(polygon, dtype=float).reshape(-1, 2)
    if len(poly) < 3 or not np.all(np.isfinite(p)):
        return math.nan
    a = poly
    b = np.roll(poly, -1, axis=0)
    edge = b - a
    length = np.hypot(edge[:, 0], edge[:, 1])
    inside = (edge[:, 0] * (p[1] - a[:, 1]) - edge[:, 1] * (p[0] - a[:, 0])) / length
    if np.all(inside >= 0.0):
        return float(inside.min())
    u = np.clip(((p - a) * edge).sum(axis=1) / length**2, 0.0, 1.0)
    nearest = a + u[:, None] * edge
    return -float(np.hypot(*(nearest - p).T).min())


def _stats(err: np.ndarray, suffix: str) -> dict[str, float]:
    """Mean, RMS and max of |err| per axis; the mean reduced as Table 2's (over axis 0 of the
    (N, 3) array), so that ``err_x_mean`` over Table 2's window is its number to the last bit."""
    e = np.abs(err)
    stats = (
        ('mean', e.mean(axis=0)),
        ('rms', np.sqrt((e**2).mean(axis=0))),
        ('max', e.max(axis=0)),
    )
    return {
        f'err_{axis}_{name}{suffix}': float(values[i])
        for name, values in stats
        for i, axis in enumerate(AXES)
    }


def _rms(values: np.ndarray) -> float:
    return float(np.sqrt(np.mean(values**2))) if values.size else math.nan


def tilt(orientation: np.ndarray) -> np.ndarray:
    """Angle of the torso's z axis from the vertical [rad] for (N, 4) quaternions x, y, z, w."""
    q = orientation / np.linalg.norm(orientation, axis=1, keepdims=True)
    r22 = 1.0 - 2.0 * (q[:, 0] ** 2 + q[:, 1] ** 2)
    return np.arccos(np.clip(r22, -1.0, 1.0))


def run_metrics(
    run: RunSeries,
    plant: PlantSeries,
    limits: ArmLimits,
    window: tuple[float, float],
    control_period: float,
    fall_tilt: float = FALL_TILT,
    fall_height: float = FALL_HEIGHT,
) -> dict[str, object]:
    """Every metric of one run (module docstring); ``window`` = (start, end) [s] of trajectory
    time for the tracking error."""
    if not len(run.t):
        raise AnalysisError(f'{run.name}: no samples')
    err = run.desired - run.measured
    start, end = window
    in_window = (run.t >= start - 1e-9) & (run.t <= end + 1e-9)
    # A run that fell before the window has no tracking error in it (None), its other metrics
    # still count.
    window_stats = (
        _stats(err[in_window], '') if in_window.any() else {k: None for k in _stats(err[:1], '')}
    )
    out: dict[str, object] = {**window_stats, **_stats(err, '_all')}
    out['peak_momentum_y'] = float(np.abs(run.momentum[:, 1]).max()) if len(run.momentum) else None
    out['peak_pitch_deg'] = float(np.degrees(np.abs(run.pitch).max())) if len(run.pitch) else None

    out['min_cop_margin'] = out['min_cop_margin_t'] = None
    if plant.cop is not None and plant.support is not None:
        margins = np.array(
            [polygon_margin(c, s) for c, s in zip(plant.cop, plant.support, strict=True)]
        )
        if np.isfinite(margins).any():
            k = int(np.nanargmin(margins))
            out['min_cop_margin'] = float(margins[k])
            out['min_cop_margin_t'] = float(plant.stamps[k])

    dt = control_period
    u = plant.commands
    out['rms_joint_accel'] = _rms(np.diff(u, axis=0) / dt) if len(u) > 1 else None
    out['rms_joint_jerk'] = _rms(np.diff(u, n=2, axis=0) / dt**2) if len(u) > 2 else None
    out['rms_arm_torque'] = _rms(plant.efforts)
    out['saturated_steps'] = int(run.saturated.any(axis=1).sum())
    out['clamped_commands'] = int((np.abs(u) > limits.velocity).any(axis=1).sum())
    margin = np.minimum(plant.positions - limits.lower, limits.upper - plant.positions)
    step, joint = np.unravel_index(int(np.argmin(margin)), margin.shape)
    out['min_joint_limit_margin'] = float(margin[step, joint])
    out['min_joint_limit_joint'] = limits.joints[joint]

    fallen = (tilt(plant.torso_orientation) > fall_tilt) | (
        plant.torso_position[:, 2] < fall_height
    )
    out['fell'] = bool(fallen.any())
    out['fall_t'] = float(plant.stamps[int(np.argmax(fallen))]) if fallen.any() else None
    return out


def plant_series_from_bag(bag_dir: Path, arm_joints: Sequence[str]) -> PlantSeries:
    """The driver's side of a recorded run (``/joint_states``, ``/arm_controller/commands``,
    the torso pose - ``/truth/torso/pose`` where the bag has it, else ``/torso/pose`` - and,
    where recorded, ``/support/cop`` and ``/support/polygon``)."""
    from fuzzypi_bag.reader import BagReader

    with BagReader(bag_dir) as bag:
        topics = bag.topics
        joints = [m.msg for m in bag.messages('/joint_states')]
        commands = [list(m.msg.data) for m in bag.messages('/arm_controller/commands')]
        pose_topic = '/truth/torso/pose' if '/truth/torso/pose' in topics else '/torso/pose'
        poses = {header_ns(m.msg): m.msg.pose for m in bag.messages(pose_topic)}
        cops = (
            {header_ns(m.msg): m.msg.point for m in bag.messages('/support/cop')}
            if '/support/cop' in topics
            else None
        )
        polygons = (
            {header_ns(m.msg): m.msg.polygon.points for m in bag.messages('/support/polygon')}
            if '/support/polygon' in topics
            else None
        )
    if not joints:
        raise AnalysisError(f'{bag_dir}: no /joint_states messages')
    stamps = [header_ns(m) for m in joints]
    index = {name: i for i, name in enumerate(joints[0].name)}
    missing = [j for j in arm_joints if j not in index]
    if missing:
        raise AnalysisError(f'{bag_dir}: /joint_states has no {missing}')
    cols = [index[j] for j in arm_joints]
    missing_pose = [k for k in stamps if k not in poses]
    if missing_pose:
        raise AnalysisError(f'{bag_dir}: no {pose_topic} for {len(missing_pose)} joint states')

    def by_stamp(store, convert):
        if store is None or not all(k in store for k in stamps):
            return None
        return [convert(store[k]) for k in stamps]

    cop = by_stamp(cops, lambda p: [p.x, p.y, p.z])
    support = by_stamp(polygons, lambda pts: np.array([[p.x, p.y] for p in pts]).reshape(-1, 2))
    return PlantSeries(
        stamps=np.array([seconds(k) for k in stamps], dtype=float),
        positions=np.array([[m.position[i] for i in cols] for m in joints], dtype=float),
        efforts=np.array([[m.effort[i] for i in cols] for m in joints], dtype=float),
        commands=np.array(commands, dtype=float).reshape(-1, len(arm_joints)),
        torso_position=np.array(
            [[poses[k].position.x, poses[k].position.y, poses[k].position.z] for k in stamps]
        ),
        torso_orientation=np.array(
            [
                [
                    poses[k].orientation.x,
                    poses[k].orientation.y,
                    poses[k].orientation.z,
                    poses[k].orientation.w,
                ]
                for k in stamps
            ]
        ),
        cop=np.array(cop, dtype=float) if cop is not None else None,
        support=tuple(support) if support is not None else None,
    )
