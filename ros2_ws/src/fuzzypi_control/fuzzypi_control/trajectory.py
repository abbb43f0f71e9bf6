"""Desired end-effector trajectory: minimum-jerk segments through timed waypoints (ROS-free).

The paper's 10 s reach in X, Y and Z (Figs. 6-8) has no published shape; ours is given in
``config/trajectory.yaml`` as offsets from the start position (world frame, REP-103: x forward,
y left, z up) with times. The implicit first waypoint is ``(t = 0, offset = 0)``; between two
waypoints the offset follows the rest-to-rest minimum-jerk polynomial

    p(tau) = p_a + (p_b - p_a) * (10 u^3 - 15 u^4 + 6 u^5),   u = (tau - t_a) / (t_b - t_a),

(zero velocity and acceleration at every waypoint). Before 0 it holds the start, after the last
waypoint it holds the final point.

API: ``MinimumJerkTrajectory(waypoints)``, ``trajectory_from_dict(mapping)``;
``traj.sample(tau) -> (offset (3,), velocity (3,))`` as tuples of floats, ``traj.duration``.
"""

from __future__ import annotations

import bisect
import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from fuzzypi_control.errors import TrajectoryError

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class Waypoint:
    """Offset [m] from the start position, world frame, reached at ``time`` [s]."""

    time: float
    offset: Vec3


class MinimumJerkTrajectory:
    """Rest-to-rest minimum-jerk segments through ``waypoints`` (times strictly increasing > 0)."""

    def __init__(self, waypoints: Sequence[Waypoint]) -> None:
        if not waypoints:
            raise TrajectoryError('waypoints: at least one waypoint is needed')
        points = [Waypoint(0.0, (0.0, 0.0, 0.0)), *waypoints]
        for i, (a, b) in enumerate(itertools.pairwise(points)):
            if not (math.isfinite(b.time) and b.time > a.time):
                raise TrajectoryError(
                    f'waypoints[{i}].time: times must be finite and increase from 0, '
                    f'got {b.time} after {a.time}'
                )
            if len(b.offset) != 3 or not all(math.isfinite(v) for v in b.offset):
                raise TrajectoryError(f'waypoints[{i}].offset: need 3 finite values [m]')
        self.waypoints = tuple(points)
        self._times = [p.time for p in points]

    @property
    def duration(self) -> float:
        return self._times[-1]

    def sample(self, tau: float) -> tuple[Vec3, Vec3]:
        """Offset [m] and velocity [m/s] at trajectory time ``tau`` [s]."""
        if tau <= 0.0:
            return self.waypoints[0].offset, (0.0, 0.0, 0.0)
        if tau >= self._times[-1]:
            return self.waypoints[-1].offset, (0.0, 0.0, 0.0)
        i = bisect.bisect_right(self._times, tau)  # waypoints[i-1].time <= tau < waypoints[i].time
        a, b = self.waypoints[i - 1], self.waypoints[i]
        T = b.time - a.time
        u = (tau - a.time) / T
        u2 = u * u
        shape = u2 * u * (10.0 - 15.0 * u + 6.0 * u2)
        rate = 30.0 * u2 * (1.0 - 2.0 * u + u2) / T  # d shape / d tau
        off = tuple(pa + (pb - pa) * shape for pa, pb in zip(a.offset, b.offset, strict=True))
        vel = tuple((pb - pa) * rate for pa, pb in zip(a.offset, b.offset, strict=True))
        return off, vel  # type: ignore[return-value]


def trajectory_from_dict(cfg: Mapping[str, Any]) -> MinimumJerkTrajectory:
    """From ``{waypoints: [{time: s, offset: [x, y, z]}, ...]}`` (``config/trajectory.yaml``)."""
    if not isinstance(cfg, Mapping) or 'waypoints' not in cfg:
        raise TrajectoryError('waypoints: missing')
    raw = cfg['waypoints']
    if not isinstance(raw, Sequence) or isinstance(raw, str):
        raise TrajectoryError('waypoints: expected a list of {time, offset}')
    points = []
    for i, wp in enumerate(raw):
        if not isinstance(wp, Mapping):
            raise TrajectoryError(f'waypoints[{i}]: expected {{time, offset}}, got {wp!r}')
        for key in ('time', 'offset'):
            if key not in wp:
                raise TrajectoryError(f'waypoints[{i}].{key}: missing')
        try:
            time = float(wp['time'])
            offset = tuple(float(v) for v in wp['offset'])
        except (TypeError, ValueError) as exc:
            raise TrajectoryError(f'waypoints[{i}]: not numbers: {exc}') from exc
        if len(offset) != 3:
            raise TrajectoryError(f'waypoints[{i}].offset: need 3 values [m], got {len(offset)}')
        points.append(Waypoint(time, offset))  # type: ignore[arg-type]
    return MinimumJerkTrajectory(points)
