"""The desired trajectory: minimum-jerk segments through timed waypoints."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from fuzzypi_control.trajectory import (
    MinimumJerkTrajectory,
    TrajectoryError,
    Waypoint,
    trajectory_from_dict,
)

ROOT = Path(__file__).resolve().parents[1]


def one_segment() -> MinimumJerkTrajectory:
    return MinimumJerkTrajectory([Waypoint(2.0, (0.2, -0.1, 0.4))])


def test_minimum_jerk_polynomial_values():
    traj = one_segment()
    off, vel = traj.sample(1.0)  # u = 0.5: shape 0.5, rate 30 * 0.0625 / 2 = 0.9375
    assert off == pytest.approx((0.1, -0.05, 0.2))
    assert vel == pytest.approx((0.2 * 0.9375, -0.1 * 0.9375, 0.4 * 0.9375))
    off, _ = traj.sample(0.5)  # u = 0.25: 10/64 - 15/256 + 6/1024 = 0.103515625
    assert off[2] == pytest.approx(0.4 * 0.103515625)


def test_starts_at_zero_and_holds_the_final_point():
    traj = one_segment()
    assert traj.sample(-1.0) == ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert traj.sample(0.0) == ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert traj.sample(2.0) == ((0.2, -0.1, 0.4), (0.0, 0.0, 0.0))
    assert traj.sample(50.0) == ((0.2, -0.1, 0.4), (0.0, 0.0, 0.0))
    assert traj.duration == 2.0


def test_velocity_is_the_derivative_and_rest_to_rest_at_waypoints():
    traj = MinimumJerkTrajectory([Waypoint(1.0, (0.1, 0.0, 0.0)), Waypoint(3.0, (0.0, 0.2, 0.3))])
    h = 1e-6
    for t in (0.3, 0.9, 1.5, 2.2, 2.9):
        (a, _), (b, _) = traj.sample(t - h), traj.sample(t + h)
        numeric = [(q - p) / (2 * h) for p, q in zip(a, b, strict=True)]
        assert traj.sample(t)[1] == pytest.approx(numeric, abs=1e-6)
    for t in (1.0 - 1e-9, 1.0, 1.0 + 1e-9):
        assert max(abs(v) for v in traj.sample(t)[1]) < 1e-6
    assert traj.sample(1.0)[0] == pytest.approx((0.1, 0.0, 0.0))


def test_project_trajectory_is_a_10s_reach_and_lift_with_the_big_shift_after_6s():
    traj = trajectory_from_dict(yaml.safe_load((ROOT / 'config' / 'trajectory.yaml').read_text()))
    assert 9.0 <= traj.duration <= 10.0
    end = traj.sample(10.0)[0]
    assert 0.05 <= end[0] <= 0.3  # forward (sized to the arm's reach, see the YAML)
    assert 0.25 <= end[2] <= 0.35  # lift
    assert abs(end[1]) <= 0.1  # a little sideways
    # Most of the lift happens after 6 s.
    assert traj.sample(6.0)[0][2] < 0.35 * end[2]
    speeds = [sum(v * v for v in traj.sample(0.01 * k)[1]) ** 0.5 for k in range(1001)]
    assert max(speeds) < 0.2  # m/s: gentle enough for the arm


@pytest.mark.parametrize(
    ('cfg', 'match'),
    [
        ({}, 'waypoints: missing'),
        ({'waypoints': []}, 'at least one'),
        ({'waypoints': [{'time': 1.0}]}, r'waypoints\[0\].offset: missing'),
        ({'waypoints': [{'time': 1.0, 'offset': [0, 0]}]}, r'waypoints\[0\].offset: need 3'),
        (
            {'waypoints': [{'time': 2.0, 'offset': [0, 0, 0]}, {'time': 1.0, 'offset': [0, 0, 0]}]},
            r'waypoints\[1\].time: times must be finite and increase',
        ),
        ({'waypoints': [{'time': 0.0, 'offset': [0, 0, 0]}]}, r'waypoints\[0\].time'),
        ({'waypoints': [{'time': 'soon', 'offset': [0, 0, 0]}]}, 'not numbers'),
    ],
)
def test_bad_waypoints_name_the_key(cfg, match):
    with pytest.raises(TrajectoryError, match=match):
        trajectory_from_dict(cfg)
