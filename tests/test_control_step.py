"""The one control step's IK side: acceleration limits on every command, ramping to rest."""

from __future__ import annotations

import numpy as np
import pytest
from fuzzypi_control.config import ik_step
from fuzzypi_control.control_step import limit_acceleration
from fuzzypi_experiments.params import node_parameters
from graph import CONFIG

LIMITS = [5.0, 5.0, 5.0, 5.0, 10.0, 10.0, 10.0]
DT = 0.004
INITIAL = [0.2, -0.1, 0.0, -1.5, 0.0, 0.0, -0.3]  # config/sim.yaml's initial_arm
UPRIGHT = ((0.0, 0.0, 1.09), (0.0, 0.0, 0.0, 1.0))


def core(limits=LIMITS):
    values = node_parameters(
        'ik_node',
        [CONFIG / 'robot.yaml', CONFIG / 'ik.yaml'],
        {'arm_acceleration_limits': limits},
    )
    step = ik_step(values)
    names = step.kinematics.joint_names
    step.joint_state(0, names, INITIAL)
    step.torso_pose(0, 'world', *UPRIGHT)
    return step


def test_inside_the_limits_a_command_passes_unchanged():
    q = np.array([0.01, -0.02, 0.0, 0.015, 0.0, 0.03, 0.0])
    out, limited = limit_acceleration(q, np.zeros(7), np.array(LIMITS), DT)
    assert out is q and not limited


def test_beyond_the_limits_the_change_is_scaled_with_its_direction_kept():
    q = np.array([0.4, -0.2, 0.0, 0.1, 0.0, 0.0, 0.0])
    out, limited = limit_acceleration(q, np.zeros(7), np.array(LIMITS), DT)
    assert limited
    assert np.max(np.abs(out) / (np.array(LIMITS) * DT)) == pytest.approx(1.0)
    assert np.allclose(out / np.linalg.norm(out), q / np.linalg.norm(q))


def test_a_fast_command_is_reached_by_ramping_and_a_stop_ramps_back_to_rest():
    step = core()
    fast = (0.0, 0.0, 0.25)  # m/s up: well beyond one step's acceleration from rest
    answers = [step.command(k, 'world', fast, (0.0, 0.0, 0.0)) for k in range(1, 200)]
    qdots = np.array([np.zeros(7)] + [a.qdot for a in answers])
    acc = np.abs(np.diff(qdots, axis=0)) / DT
    assert answers[0].limited and not answers[-1].limited  # ramped up, then tracking
    assert np.all(acc <= np.array(LIMITS) * (1 + 1e-12))
    # The stream stops: one halt step per period, each within the limits, down to rest.
    ramp = [step.halt_step() for _ in range(200)]
    steps = np.array([qdots[-1], *ramp])
    assert np.all(np.abs(np.diff(steps, axis=0)) / DT <= np.array(LIMITS) * (1 + 1e-12))
    assert step.at_rest and np.all(steps[-1] == 0.0)
    moving = np.abs(steps[:, 3])  # the elbow's speed falls monotonically, no overshoot
    assert np.all(np.diff(moving) <= 1e-15) and np.all(
        np.sign(steps[:, 3]) * np.sign(steps[0, 3]) >= 0
    )


def test_a_refused_command_steps_towards_rest_within_the_limits():
    step = core()
    for k in range(1, 100):
        moving = step.command(k, 'world', (0.1, 0.0, 0.0), (0.0, 0.0, 0.0))
    refused = step.command(100, 'torso', (0.1, 0.0, 0.0), (0.0, 0.0, 0.0))  # foreign frame
    assert refused.result is None and 'frame' in refused.reason
    change = np.abs(np.array(refused.qdot) - np.array(moving.qdot)) / DT
    assert np.all(change <= np.array(LIMITS) * (1 + 1e-12)) and refused.limited
    assert np.linalg.norm(refused.qdot) < np.linalg.norm(moving.qdot)


def test_without_limits_a_refused_command_is_a_zero_at_once():
    step = core(limits=[])
    step.command(1, 'world', (0.1, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert step.command(2, 'torso', (0.1, 0.0, 0.0), (0.0, 0.0, 0.0)).qdot == [0.0] * 7
    assert step.halt_step() == [0.0] * 7 and step.at_rest
