"""A long random-target run in the PyBullet humanoid (fuzzypi_sim.world, in-process, closed loop):
no arm joint ever passes its limit, and joint limit avoidance keeps the joints nearer mid-range.

Loop per control step: P control of the end-effector toward the current target in the world
(speed-limited), world -> torso frame with the measured torso orientation, IKSolver.solve,
HumanoidWorld.step. Run it with ``-s`` to see both figures.
"""

from __future__ import annotations

from pathlib import Path

import fuzzypi_sim.world as world_mod  # a broken workspace overlay fails here, never skips
import numpy as np
import pytest
import yaml
from fuzzypi_control.ik import IKConfig, IKSolver
from fuzzypi_control.kinematics import ArmKinematics, matrix_from_pose

ROOT = Path(__file__).resolve().parents[1]
ROBOT = yaml.safe_load((ROOT / 'config' / 'robot.yaml').read_text())['/**']['ros__parameters']

pytestmark = [pytest.mark.slow, pytest.mark.timeout(300)]

TARGETS = 8
HOLD = 4.0  # s per target
KP = 3.0  # 1/s
SPEED = 0.15  # m/s (faster random reaches can topple the standing robot)
# The IK never commands a joint past (limit - margin), but the light wrist servos (kv 3 N m s/rad)
# let a joint held at zero drift a few 0.01 rad under the arm's motion: 0.02 rad of margin was
# measured too small (0.024 rad past a wrist limit), 0.05 rad keeps the measured joints inside.
MARGIN = 0.05
# Targets: FK of random configurations in the middle of every range (a wider band reaches into
# the body or swings the 10 kg arm hard enough to topple the free-standing robot).
BAND = 0.2


def run(jla_gain: float, seed: int = 3) -> dict:
    kin = ArmKinematics.from_urdf(
        ROOT / ROBOT['urdf_path'], ROBOT['base_link'], ROBOT['ee_link'], ROBOT['arm_joints']
    )
    solver = IKSolver(kin, IKConfig(jla_gain=jla_gain, position_margin=MARGIN))
    lo, hi = kin.limits.lower, kin.limits.upper
    mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    dt = ROBOT['control_period']
    rng = np.random.default_rng(seed)
    cfg = world_mod.WorldConfig(
        urdf_path=ROBOT['urdf_path'], control_period=dt, arm_joints=tuple(ROBOT['arm_joints'])
    )
    offsets, worst_over, errors = [], -np.inf, []
    with world_mod.HumanoidWorld(cfg) as world:
        state = world.state()
        for _ in range(TARGETS):
            q_goal = rng.uniform(lo + BAND * (hi - lo), hi - BAND * (hi - lo))
            T_wt = matrix_from_pose(state.torso_position, state.torso_orientation)
            target = kin.ee_position_world(q_goal, T_wt)
            for _ in range(round(HOLD / dt)):
                q = state.position_of(ROBOT['arm_joints'])
                T_wt = matrix_from_pose(state.torso_position, state.torso_orientation)
                err = target - kin.ee_position_world(q, T_wt)
                v = KP * err
                speed = np.linalg.norm(v)
                if speed > SPEED:
                    v *= SPEED / speed
                qdot = solver.solve(q, T_wt[:3, :3].T @ v, dt).qdot
                state = world.step(qdot)
                if state.fallen:
                    raise AssertionError(f'robot fell at t={state.time:.2f} s, q={q}')
                q = state.position_of(ROBOT['arm_joints'])
                worst_over = max(worst_over, float(np.max(np.maximum(q - hi, lo - q))))
                offsets.append(np.abs(q - mid) / half)
            errors.append(float(np.linalg.norm(err)))
        assert not state.fallen
    offsets = np.array(offsets)
    return {
        'mean_offset': float(offsets.mean()),  # 0 = every joint at mid-range, 1 = at a limit
        'max_offset': float(offsets.max()),
        'worst_over_limit': worst_over,  # < 0: the closest any joint came to a limit [rad]
        'reached': sum(e < 0.02 for e in errors),  # targets ended within 2 cm
        'final_errors': [round(e, 4) for e in errors],
        'steps': len(offsets),
    }


def test_random_targets_stay_in_limits_and_jla_keeps_joints_nearer_mid_range():
    off = run(jla_gain=0.0)
    on = run(jla_gain=1.0)
    print(f'\nJLA off: {off}\nJLA on:  {on}')
    for res in (off, on):
        assert res['worst_over_limit'] <= 0.0, f'a joint passed its limit: {res}'
        # Most targets are reached; some lie where the arm meets its own body (the physics
        # blocks it while the IK reports no warning).
        assert res['reached'] >= TARGETS // 2
    assert on['mean_offset'] < off['mean_offset']
