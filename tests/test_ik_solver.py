"""Redundancy resolution (paper eq. 5-7), singularity handling and limits of the IK core."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from fuzzypi_control.ik import (
    IKConfig,
    IKConfigError,
    IKInputError,
    IKSolver,
    IKStatus,
    damped_inverse_gains,
    jla_criterion,
    jla_gradient,
    null_space_basis_rows,
    position_velocity_bounds,
    pseudoinverse,
    singularity_scale,
    uniform_scale_into_bounds,
)
from fuzzypi_control.kinematics import ArmKinematics
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

ROOT = Path(__file__).resolve().parents[1]
ROBOT = yaml.safe_load((ROOT / 'config' / 'robot.yaml').read_text())['/**']['ros__parameters']
THOR = ROOT / ROBOT['urdf_path']
TEST_ARM = ROOT / 'tests' / 'data' / 'seven_dof_arm.urdf'
DT = ROBOT['control_period']
# The humanoid's URDF must be there (a missing model is a broken checkout, not a reason to test
# another arm): from_urdf raises KinematicsError naming the file.
KIN = ArmKinematics.from_urdf(THOR, ROBOT['base_link'], ROBOT['ee_link'], ROBOT['arm_joints'])
LO, HI = KIN.limits.lower, KIN.limits.upper
ELBOW = ROBOT['arm_joints'].index('r_elbow_pitch')


def cond(q, full=False) -> float:
    s = np.linalg.svd(KIN.task_jacobian(q, full=full), compute_uv=False)
    return math.inf if s[-1] == 0 else s[0] / s[-1]


def configs(count, seed, margin=0.0):
    return np.random.default_rng(seed).uniform(LO + margin, HI - margin, size=(count, KIN.n))


def near_singular(elbow: float) -> np.ndarray:
    """Arm hanging with the elbow almost straight: the position Jacobian loses the radial row.

    On the THOR-RD arm q = 0 is exactly singular (elbow straight at its upper limit).
    """
    q = np.zeros(KIN.n)
    q[ELBOW] = elbow
    return q


# --------------------------------------------------------------------------- eq. 5 algebra
def test_null_space_projector_annihilates_the_jacobian():
    worst = 0.0
    for q in configs(1000, seed=1):
        for full in (False, True):
            J = KIN.task_jacobian(q, full=full)
            Jp, _, s, Vt = pseudoinverse(J, 0.01, 0.01)
            Vr = null_space_basis_rows(s, Vt)
            N = np.eye(KIN.n) - Vr.T @ Vr
            worst = max(worst, np.abs(J @ N).max())
            if s[-1] >= 0.01:  # undamped region: N is exactly I - J+ J of eq. 5
                worst = max(worst, np.abs(J @ (np.eye(KIN.n) - Jp @ J)).max())
    assert worst <= 1e-13


def test_null_space_projector_is_exact_even_when_damped():
    q = near_singular(-1e-4)
    J = KIN.task_jacobian(q)
    _, _, s, Vt = pseudoinverse(J, 0.01, 0.01)
    assert s[-1] < 0.01  # damping active
    Vr = null_space_basis_rows(s, Vt)
    assert np.abs(J @ (np.eye(KIN.n) - Vr.T @ Vr)).max() <= 1e-13


@pytest.mark.parametrize('full', [False, True])
def test_task_velocity_is_met_exactly_away_from_singularities(full):
    solver = IKSolver(KIN, IKConfig(full_pose=full, jla_gain=0.5))
    rng = np.random.default_rng(2)
    checked = 0
    for q in configs(400, seed=3, margin=0.2):
        s = np.linalg.svd(KIN.task_jacobian(q, full=full), compute_uv=False)
        if s[0] / s[-1] > (20 if full else 10) or s[-1] < solver.config.singular_value_threshold:
            continue
        x = rng.uniform(-0.05, 0.05, size=6 if full else 3)
        r = solver.solve(q, x, DT)
        if r.status != IKStatus.NO_WARNING:
            continue
        J = KIN.task_jacobian(q, full=full)
        assert np.abs(J @ r.qdot - x).max() <= 1e-12
        checked += 1
    assert checked >= 40


def test_joint_limit_term_moves_only_the_null_space_and_reduces_h():
    """x_dot = 0 with JLA on: the end-effector stays, H (eq. 7) falls."""
    solver = IKSolver(KIN, IKConfig(jla_gain=1.0))
    q = LO + 0.15 * (HI - LO)  # every joint far from mid-range
    p0 = KIN.fk(q)[:3, 3]
    h0 = jla_criterion(q, LO, HI, 2.0)
    for _ in range(500):
        q = q + solver.solve(q, np.zeros(3), DT).qdot * DT
    drift = np.linalg.norm(KIN.fk(q)[:3, 3] - p0)
    assert drift < 1e-4  # first-order null motion: only the Euler step's curvature remains
    assert jla_criterion(q, LO, HI, 2.0) < h0 - 0.05


@pytest.mark.parametrize('p', [1.5, 2.0, 4.0])
def test_jla_gradient_is_minus_the_derivative_of_eq7(p):
    h = 1e-7
    for q in configs(30, seed=4):
        g = jla_gradient(q, LO, HI, p)
        fd = np.array(
            [
                (jla_criterion(q + h * e, LO, HI, p) - jla_criterion(q - h * e, LO, HI, p))
                / (2 * h)
                for e in np.eye(KIN.n)
            ]
        )
        assert np.allclose(g, -fd, atol=1e-6)
    assert not np.any(jla_gradient(0.5 * (LO + HI), LO, HI, 2.0))


def test_jla_gradient_ignores_joints_without_limits():
    lo = np.array([-1.0, -np.inf])
    hi = np.array([1.0, np.inf])
    g = jla_gradient(np.array([0.5, 3.0]), lo, hi, 2.0)
    assert g[1] == 0.0 and g[0] < 0.0


# --------------------------------------------------------------------------- singularities
def test_singularity_scale_law():
    assert singularity_scale(10.0, 25.0, 50.0) == 1.0
    assert singularity_scale(37.5, 25.0, 50.0) == pytest.approx(0.5)
    assert singularity_scale(50.0, 25.0, 50.0) == 0.0
    assert singularity_scale(math.inf, 25.0, 50.0) == 0.0


@pytest.mark.parametrize('mode', ['damped', 'truncated'])
def test_inverse_gains_are_bounded_and_exact_above_threshold(mode):
    s = np.array([0.8, 0.3, 0.02])
    assert np.allclose(damped_inverse_gains(s, 0.01, 0.01, mode), 1.0 / s)
    small = np.logspace(-12, -2, 200)
    g = damped_inverse_gains(np.sort(small)[::-1], 0.01, 0.01, mode)
    assert np.all(g <= 100.0 + 1e-9)  # max(1/threshold, 1/(2 damping))
    assert damped_inverse_gains(np.array([1.0, 0.0]), 0.01, 0.01, mode)[-1] == 0.0


@pytest.mark.parametrize('mode', ['damped', 'truncated'])
def test_joint_speeds_stay_bounded_near_a_singularity(mode):
    """Velocity limits off, JLA off: the damping alone bounds |q_dot| where the plain pseudoinverse
    explodes."""
    cfg = IKConfig(
        singular_value_mode=mode,
        jla_gain=0.0,
        velocity_limits=(1e9,) * KIN.n,
        singularity_lower=1e6,
        singularity_upper=2e6,
    )  # no slow-down either
    solver = IKSolver(KIN, cfg)
    rng = np.random.default_rng(5)
    worst = worst_plain = 0.0
    for elbow in -np.logspace(-9, -2, 30):
        q = near_singular(elbow)
        for _ in range(10):
            x = rng.normal(size=3)
            x *= 0.1 / np.linalg.norm(x)
            worst = max(worst, np.linalg.norm(solver.solve(q, x, DT).qdot))
            worst_plain = max(worst_plain, np.linalg.norm(np.linalg.pinv(KIN.task_jacobian(q)) @ x))
    assert worst <= 0.1 * 100.0  # |x| times the gain bound
    assert worst_plain > 1e3  # what the undamped pseudoinverse would command


def shoulder_centre() -> np.ndarray:
    """Closest point between the first two joint axes (they intersect on a humanoid shoulder)."""
    w1, w2 = KIN.Slist[:3, 0], KIN.Slist[:3, 1]
    p1, p2 = (np.cross(KIN.Slist[:3, i], KIN.Slist[3:, i]) for i in (0, 1))  # points on the axes
    A = np.array([[w1 @ w1, -w1 @ w2], [w1 @ w2, -w2 @ w2]])
    b = np.array([(p2 - p1) @ w1, (p2 - p1) @ w2])
    t1, t2 = np.linalg.solve(A, b)
    return 0.5 * (p1 + t1 * w1 + p2 + t2 * w2)


def radial_up(q) -> np.ndarray:
    """Unit task direction from the end-effector toward the shoulder: with the arm stretched it
    leaves the singularity (found from the geometry, not from the solver's SVD)."""
    d = shoulder_centre() - KIN.fk(q)[:3, 3]
    return d / np.linalg.norm(d)


def test_motion_deeper_into_the_singularity_is_halted():
    solver = IKSolver(KIN, IKConfig(jla_gain=0.0))
    q = near_singular(-0.005)
    assert cond(q) > solver.config.singularity_upper
    down = -radial_up(q)
    r = solver.solve(q, 0.1 * down, DT)
    assert r.status == IKStatus.HALT_FOR_SINGULARITY
    assert r.singularity_scale == 0.0
    achieved = KIN.task_jacobian(q) @ r.qdot
    # The geometric "down" and the SVD's deepest direction differ by a few mrad, so what is left
    # of the command (its part orthogonal to the deepest direction) is a tiny sideways motion.
    assert achieved @ down <= 1e-4 * 0.1
    assert np.linalg.norm(achieved) <= 0.01 * 0.1


def test_motion_leaving_the_singularity_still_moves_the_arm_out():
    """From inside the halt zone a command toward the shoulder is allowed and brings the arm out
    (MoveIt Servo's non-directional halt would keep it stuck)."""
    solver = IKSolver(KIN, IKConfig(jla_gain=0.0))
    q = near_singular(-0.005)
    up = radial_up(q)
    assert cond(q) > solver.config.singularity_upper
    z0 = KIN.fk(q)[:3, 3] @ up
    first = solver.solve(q, 0.05 * up, DT)
    assert first.status not in (IKStatus.HALT_FOR_SINGULARITY, IKStatus.DECELERATE_FOR_SINGULARITY)
    assert np.linalg.norm(first.qdot) > 0.1
    for _ in range(250):  # 1 s
        q = q + solver.solve(q, 0.05 * up, DT).qdot * DT
    assert cond(q) < solver.config.singularity_lower
    assert KIN.fk(q)[:3, 3] @ up - z0 > 0.01  # moved > 1 cm toward the shoulder


def test_decelerates_between_the_thresholds():
    solver = IKSolver(KIN, IKConfig(jla_gain=0.0))
    lower, upper = solver.config.singularity_lower, solver.config.singularity_upper
    for elbow in -np.linspace(0.005, 0.3, 300):
        q = near_singular(elbow)
        if lower < cond(q) < upper:
            break
    else:
        pytest.fail('no configuration between the thresholds found')
    r = solver.solve(q, -0.1 * radial_up(q), DT)
    assert r.status == IKStatus.DECELERATE_FOR_SINGULARITY
    assert 0.0 < r.singularity_scale < 1.0
    tangent = np.cross(radial_up(q), [1.0, 0.0, 0.0])
    x = 0.01 * tangent / np.linalg.norm(tangent)
    r2 = solver.solve(q, x, DT)
    achieved = KIN.task_jacobian(q) @ r2.qdot
    assert achieved @ x > 0.95 * (x @ x)  # sideways motion is (almost) not slowed


# --------------------------------------------------------------------------- limits
def test_velocity_limits_scale_uniformly_and_keep_direction():
    solver = IKSolver(KIN, IKConfig(jla_gain=0.0))
    q = 0.5 * (LO + HI)
    x = np.array([2.0, -1.0, 1.5])  # far beyond what the joints can do
    r = solver.solve(q, x, DT)
    assert r.status == IKStatus.VELOCITY_LIMIT
    assert r.scale < 1.0
    assert np.all(np.abs(r.qdot) <= solver.vmax + 1e-12)
    assert np.isclose(np.abs(r.qdot / solver.vmax).max(), 1.0)
    achieved = KIN.task_jacobian(q) @ r.qdot
    assert np.allclose(achieved, r.scale * x, atol=1e-12)  # same direction, shorter


def test_joint_at_a_bound_saturates_and_the_others_keep_the_task():
    solver = IKSolver(KIN, IKConfig(jla_gain=0.0))
    rng = np.random.default_rng(6)
    hits = 0
    for q in configs(300, seed=7, margin=0.3):
        j = rng.integers(KIN.n)
        x = rng.uniform(-0.05, 0.05, size=3)
        free = solver.solve(q, x, DT)
        if free.status != IKStatus.NO_WARNING or abs(free.qdot[j]) < 0.05 or cond(q) > 10:
            continue
        q = q.copy()
        q[j] = HI[j] if free.qdot[j] > 0 else LO[j]  # put the joint on the bound it heads to
        r = solver.solve(q, x, DT)
        if r.status != IKStatus.JOINT_BOUND:
            continue
        hits += 1
        assert LO[j] <= q[j] + r.qdot[j] * DT <= HI[j]
        assert r.qdot[j] == 0.0
        assert np.abs(KIN.task_jacobian(q) @ r.qdot - x).max() <= 1e-9  # redundancy kept it
    assert hits >= 20


def test_bounds_and_uniform_scale_helpers():
    lo, hi = position_velocity_bounds(
        np.array([0.0, 0.99, 1.2]),
        np.array([-1.0] * 3),
        np.array([1.0] * 3),
        np.array([2.0] * 3),
        0.01,
    )
    assert np.allclose(lo, [-2.0, -2.0, -2.0])
    assert np.allclose(hi, [2.0, 1.0, 0.0])  # beyond the upper limit: may only come back
    c, j = uniform_scale_into_bounds(np.array([1.0, 2.0, 0.0]), lo, hi)
    assert c == pytest.approx(0.5) and j == 1
    assert uniform_scale_into_bounds(np.zeros(3), lo, hi) == (1.0, -1)


def limited_solver(full=False, mode='damped', gain=1.0):
    return IKSolver(KIN, IKConfig(full_pose=full, singular_value_mode=mode, jla_gain=gain))


SOLVERS = {
    (f, m, g): limited_solver(f, m, g)
    for f in (False, True)
    for m in ('damped', 'truncated')
    for g in (0.0, 1.0, 10.0)
}


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    u=st.lists(st.floats(-0.05, 1.05), min_size=7, max_size=7),
    x=st.lists(st.floats(-3.0, 3.0), min_size=6, max_size=6),
    dt=st.floats(1e-4, 0.05),
    full=st.booleans(),
    mode=st.sampled_from(['damped', 'truncated']),
    gain=st.sampled_from([0.0, 1.0, 10.0]),
)
def test_property_never_exceeds_velocity_or_position_limits(u, x, dt, full, mode, gain):
    """Any state (even slightly outside the range) and any command: |q_dot| <= limit, and a step
    of dt never ends past a limit unless it started there, in which case it does not go further."""
    q = LO + np.asarray(u) * (HI - LO)
    solver = SOLVERS[(full, mode, gain)]
    r = solver.solve(q, np.asarray(x[:6] if full else x[:3]), dt)
    assert np.all(np.isfinite(r.qdot))
    assert np.all(np.abs(r.qdot) <= solver.vmax * (1 + 1e-12))
    q_next = q + r.qdot * dt
    inside = (q >= LO) & (q <= HI)
    tol = 1e-12
    assert np.all(q_next[inside] >= LO[inside] - tol)
    assert np.all(q_next[inside] <= HI[inside] + tol)
    below, above = q < LO, q > HI
    assert np.all(r.qdot[below] >= 0.0)
    assert np.all(r.qdot[above] <= 0.0)


# --------------------------------------------------------------------------- errors
def test_bad_inputs_are_refused_with_the_cause():
    solver = IKSolver(KIN)
    q = np.zeros(KIN.n)
    with pytest.raises(IKInputError, match='shape'):
        solver.solve(q[:6], np.zeros(3), DT)
    with pytest.raises(IKInputError, match='not finite'):
        solver.solve(np.full(KIN.n, np.nan), np.zeros(3), DT)
    with pytest.raises(IKInputError, match='expected \\(3,\\)'):
        solver.solve(q, np.zeros(6), DT)
    with pytest.raises(IKInputError, match='task velocity is not finite'):
        solver.solve(q, [0.0, math.inf, 0.0], DT)
    with pytest.raises(IKInputError, match='dt'):
        solver.solve(q, np.zeros(3), 0.0)


@pytest.mark.parametrize(
    ('kwargs', 'match'),
    [
        ({'singular_value_mode': 'svd'}, 'singular_value_mode'),
        ({'singularity_lower': 50.0, 'singularity_upper': 25.0}, 'greater than'),
        ({'jla_p': 0.5}, 'jla_p'),
        ({'damping': 0.0}, 'damping must be > 0'),
        ({'jla_gain': -1.0}, 'jla_gain'),
        ({'velocity_scale': math.nan}, 'velocity_scale'),
        ({'velocity_limits': (1.0, -1.0)}, 'velocity_limits'),
    ],
)
def test_bad_config_is_refused_with_the_parameter_name(kwargs, match):
    with pytest.raises(IKConfigError, match=match):
        IKConfig(**kwargs)


def test_velocity_limit_override_must_fit_the_arm():
    with pytest.raises(IKConfigError, match='7 joints'):
        IKSolver(KIN, IKConfig(velocity_limits=(1.0, 1.0)))


def test_config_from_the_node_yaml():
    params = yaml.safe_load((ROOT / 'config' / 'ik.yaml').read_text())['ik_node']['ros__parameters']
    cfg = IKConfig.from_mapping(params)  # node-only keys (cmd_topic, ...) are ignored
    assert cfg.velocity_limits is None  # [0.0] = the URDF's
    assert cfg.singularity_upper > cfg.singularity_lower
    assert IKConfig.from_mapping(
        {'jla_gain': 2, 'velocity_limits': [1, 2, 3, 4, 5, 6, 7]}
    ).velocity_limits == (1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0)
    with pytest.raises(IKConfigError, match='jla_gain'):
        IKConfig.from_mapping({'jla_gain': 'high'})


ARM = ArmKinematics.from_urdf(TEST_ARM, ROBOT['base_link'], ROBOT['ee_link'], ROBOT['arm_joints'])
ARM_SOLVER = IKSolver(ARM, IKConfig(jla_gain=1.0))


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    u=st.lists(st.floats(0.0, 1.0), min_size=7, max_size=7),
    x=st.lists(st.floats(-3.0, 3.0), min_size=3, max_size=3),
    dt=st.floats(1e-4, 0.05),
)
def test_property_holds_on_another_seven_dof_chain(u, x, dt):
    """The same guarantees on the deliberately awkward test arm of tests/data."""
    lo, hi = ARM.limits.lower, ARM.limits.upper
    q = lo + np.asarray(u) * (hi - lo)
    r = ARM_SOLVER.solve(q, np.asarray(x), dt)
    assert np.all(np.abs(r.qdot) <= ARM_SOLVER.vmax * (1 + 1e-12))
    q_next = q + r.qdot * dt
    assert np.all(q_next >= lo - 1e-12) and np.all(q_next <= hi + 1e-12)
