"""The compiled code (fuzzypi_native) against its Python/numpy reference, the oracle.

Each compiled function of the control step has a readable twin in fuzzypi_control:
``IKSolver.solve_reference`` (and ``torso_task_velocity``, LAPACK's SVD, ``ArmKinematics.fk``, the
C library's sin and cos), ``controllers.control_law``, ``kinematics.matrix_from_pose`` and
``control_step.limit_acceleration``; each of the plant's bookkeeping one in fuzzypi_sim:
``servo.ServoReference``, ``momentum.momentum_about`` and ``balance.convex_hull``. On
property-based inputs both must agree within 1e-12 (``close``); the controller, the pose and the
hull, whose compiled code is the same operations in the same order, to the bit. The MuJoCo
plant's compiled loop (``MujocoPlant``) is held to its Python loop, state by state and to the
bit, in tests/test_mujoco.py.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import fuzzypi_native as native
import numpy as np
import pytest
import yaml
from fuzzypi_control.config import config_from_parameters
from fuzzypi_control.control_step import limit_acceleration
from fuzzypi_control.controllers import (
    AntiWindup,
    EndEffectorController,
    Mode,
    control_law,
)
from fuzzypi_control.fuzzy import ErrorSignal, MomentumSignal, scheduler_from_dict
from fuzzypi_control.ik import IKConfig, IKSolver, torso_task_velocity
from fuzzypi_control.kinematics import ArmKinematics, matrix_from_pose
from fuzzypi_experiments.params import node_parameters
from fuzzypi_sim.balance import convex_hull
from fuzzypi_sim.momentum import momentum_about
from fuzzypi_sim.servo import ServoReference
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

ROOT = Path(__file__).resolve().parents[1]
ROBOT = yaml.safe_load((ROOT / 'config' / 'robot.yaml').read_text())['/**']['ros__parameters']
CHAIN = (ROBOT['base_link'], ROBOT['ee_link'], ROBOT['arm_joints'])
THOR = ArmKinematics.from_urdf(ROOT / ROBOT['urdf_path'], *CHAIN)
TEST_ARM = ArmKinematics.from_urdf(ROOT / 'tests' / 'data' / 'seven_dof_arm.urdf', *CHAIN)
TOL = 1e-12
SETTINGS = settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])

finite = st.floats(-1.0, 1.0, allow_nan=False, allow_infinity=False)
# A Jacobian's entries: metres and unit axes, 0 or not below 1e-6 in size (no subnormal squares).
entries = st.one_of(st.just(0.0), finite.filter(lambda v: abs(v) >= 1e-6))
inner = st.floats(0.02, 0.98)  # where in its range a joint is


def close(a, b, tol: float = TOL) -> bool:
    """``|a - b| <= tol * max(1, |b|)`` elementwise: equal within 1e-12."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    return a.shape == b.shape and bool(np.all(np.abs(a - b) <= tol * np.maximum(1.0, np.abs(b))))


# --------------------------------------------------------------------------- the SVD
@st.composite
def matrices(draw):
    m = draw(st.sampled_from([1, 2, 3, 6]))
    k = draw(st.integers(1, 9))
    J = draw(hnp.arrays(float, (m, k), elements=entries))
    if draw(st.booleans()) and k > 1:  # rank-deficient: a repeated (scaled) column or a zero one
        J[:, -1] = draw(st.sampled_from([0.0, 1.0, -2.5])) * J[:, 0]
    return J


@SETTINGS
@given(matrices())
def test_the_svd_equals_lapacks_and_is_a_decomposition(J):
    U, s, Vt = native.svd(J)
    r = min(J.shape)
    assert U.shape == (J.shape[0], r) and s.shape == (r,) and Vt.shape == (r, J.shape[1])
    s_ref = np.linalg.svd(J, compute_uv=False)
    scale = max(1.0, float(s_ref[0]))
    assert np.all(np.abs(s - s_ref) <= TOL * scale)
    assert np.all(np.diff(s) <= 0.0)  # falling, as LAPACK's
    assert close((U * s) @ Vt, J)
    assert close(U.T @ U, np.eye(r)) and close(Vt @ Vt.T, np.eye(r))


# --------------------------------------------------------------------------- kinematics
@SETTINGS
@given(st.floats(-1e5, 1e5))
def test_sine_and_cosine_are_the_c_librarys_within_a_rounding(x):
    s, c = native.sin_cos(x)
    assert abs(s - math.sin(x)) <= 2.3e-16 and abs(c - math.cos(x)) <= 2.3e-16


def joint_vectors(n: int = 7):
    return hnp.arrays(float, (n,), elements=st.floats(-2 * math.pi, 2 * math.pi))


@SETTINGS
@given(joint_vectors(), st.sampled_from([THOR, TEST_ARM]))
def test_forward_kinematics_equals_numpys(q, kin):
    compiled, reference = IKSolver(kin), IKSolver(kin, compiled=False)
    assert close(compiled.fk(q), reference.fk(q))
    base = matrix_from_pose((0.1, -0.2, 1.0), (0.1, 0.2, -0.3, 0.9))
    assert close(compiled.fk_world(q, base), reference.fk_world(q, base))


# --------------------------------------------------------------------------- the IK step
@st.composite
def ik_cases(draw, outside: bool = False):
    kin = draw(st.sampled_from([THOR, TEST_ARM]))
    full = draw(st.booleans())
    config = IKConfig(
        full_pose=full,
        singular_value_mode=draw(st.sampled_from(['damped', 'truncated'])),
        singular_value_threshold=draw(st.sampled_from([0.01, 0.05, 0.2])),
        damping=draw(st.sampled_from([0.01, 0.1])),
        jla_gain=draw(st.sampled_from([0.0, 0.5, 1.0, 3.0])),
        jla_p=draw(st.sampled_from([1.0, 2.0, 3.5])),
        singularity_lower=draw(st.sampled_from([5.0, 25.0])),
        singularity_upper=draw(st.sampled_from([30.0, 60.0])),
        velocity_scale=draw(st.sampled_from([0.2, 1.0])),
        position_margin=draw(st.sampled_from([0.0, 0.05])),
    )
    margin = config.position_margin  # the range the solver keeps to
    lo = np.where(np.isfinite(kin.limits.lower), kin.limits.lower + margin, -math.pi)
    hi = np.where(np.isfinite(kin.limits.upper), kin.limits.upper - margin, math.pi)
    u = draw(hnp.arrays(float, (kin.n,), elements=st.floats(-0.1, 1.1) if outside else inner))
    q = lo + u * (hi - lo)
    speed = draw(st.sampled_from([0.01, 0.3, 3.0]))
    x = speed * draw(hnp.arrays(float, (6 if full else 3,), elements=entries))
    dt = draw(st.sampled_from([0.001, 0.004, 0.05]))
    return kin, config, q, x, dt


def assert_same_result(a, b):
    assert a.status == b.status and a.saturated == b.saturated
    assert close(a.qdot, b.qdot), np.abs(a.qdot - b.qdot).max()
    assert close(a.T, b.T)
    for name in ('condition_number', 'singularity_scale', 'scale'):
        x, y = getattr(a, name), getattr(b, name)
        assert (x == y) if math.isinf(y) else close(x, y), name


@SETTINGS
@given(ik_cases())
def test_the_ik_step_equals_its_numpy_reference(case):
    kin, config, q, x, dt = case
    compiled, reference = IKSolver(kin, config), IKSolver(kin, config, compiled=False)
    assert_same_result(compiled.solve(q, x, dt), reference.solve(q, x, dt))


@SETTINGS
@given(ik_cases(outside=True))
def test_outside_the_range_the_ik_step_gives_the_same_velocities(case):
    """A joint outside its range may only move back (its bound there is 0): whether one whose
    velocity is of rounding size gets saturated is a decision on the last bits, which the two
    may take apart; the velocities still agree."""
    kin, config, q, x, dt = case
    compiled, reference = IKSolver(kin, config), IKSolver(kin, config, compiled=False)
    a, b = compiled.solve(q, x, dt), reference.solve(q, x, dt)
    assert close(a.qdot, b.qdot), np.abs(a.qdot - b.qdot).max()


@SETTINGS
@given(ik_cases(), st.tuples(finite, finite, finite, finite))
def test_a_world_command_is_solved_as_its_torso_axes_twin(case, quaternion):
    kin, config, q, x, dt = case
    if np.linalg.norm(quaternion) < 1e-3:
        quaternion = (0.0, 0.0, 0.0, 1.0)
    T = matrix_from_pose((0.0, 0.1, 1.0), quaternion)
    linear, angular = tuple(x[:3]), tuple(x[3:]) if len(x) == 6 else (0.0, 0.0, 0.0)
    compiled = IKSolver(kin, config).solve_world(q, T, linear, angular, dt)
    v = torso_task_velocity(T, linear, angular, config.full_pose)
    assert_same_result(compiled, IKSolver(kin, config, compiled=False).solve_reference(q, v, dt))


def test_inputs_the_compiled_solver_refuses_are_named_by_the_checks():
    solver = IKSolver(THOR)
    q = np.zeros(7)
    for bad_q, x, dt, message in (
        (np.full(7, math.nan), np.zeros(3), 0.004, 'q is not finite'),
        (q, np.array([0.0, math.inf, 0.0]), 0.004, 'task velocity is not finite'),
        (q, np.zeros(3), 0.0, 'dt must be finite and > 0'),
        (q, np.zeros(6), 0.004, 'task velocity has shape'),
    ):
        with pytest.raises(ValueError, match=message):
            solver.solve(bad_q, x, dt)


# --------------------------------------------------------------------------- small twins
@SETTINGS
@given(st.tuples(finite, finite, finite), st.tuples(finite, finite, finite, finite))
def test_the_pose_matrix_is_the_same_doubles(position, quaternion):
    compiled = native.matrix_from_pose(position, quaternion)
    if np.linalg.norm(quaternion) < 1e-9:
        assert compiled is None  # refused, as the reference refuses it (naming why)
        return
    assert np.array_equal(compiled, matrix_from_pose(position, quaternion))


@SETTINGS
@given(
    hnp.arrays(float, (7,), elements=finite),
    hnp.arrays(float, (7,), elements=finite),
    hnp.arrays(float, (7,), elements=st.floats(0.5, 20.0)),
)
def test_acceleration_limits_equal_the_reference(qdot, last, limits):
    out, limited = native.limit_acceleration(qdot, last, limits, 0.004)
    ref, ref_limited = limit_acceleration(qdot, last, limits, 0.004)
    assert limited == ref_limited and close(out, ref)


# --------------------------------------------------------------------------- the control law
def _base_config():
    p = node_parameters('fuzzy_pi_node', [ROOT / 'config' / 'fuzzy_pi.yaml'])
    p['rules_path'] = str(ROOT / 'config' / 'fuzzy_rules.yaml')
    p['trajectory_path'] = str(ROOT / 'config' / 'trajectory.yaml')
    return config_from_parameters(p)


BASE = _base_config()
RULES = yaml.safe_load((ROOT / 'config' / 'fuzzy_rules.yaml').read_text())


@st.composite
def controller_configs(draw):
    rules = dict(RULES, conjunction=draw(st.sampled_from(['min', 'product'])))
    return replace(
        BASE,
        scheduler=scheduler_from_dict(rules),
        mode=draw(st.sampled_from(list(Mode))),
        anti_windup=draw(st.sampled_from(list(AntiWindup))),
        back_calculation_gain=draw(st.sampled_from([0.5, 2.0])),
        integral_limit=draw(st.sampled_from([0.0, 0.01])),
        speed_limit=draw(st.sampled_from([0.0, 0.02, 0.5])),
        feedforward=draw(st.booleans()),
        error_signal=draw(st.sampled_from(list(ErrorSignal))),
        momentum_signal=draw(st.sampled_from(list(MomentumSignal))),
        momentum_filter_tau=draw(st.sampled_from([0.0, 0.05])),
    )


steps = st.lists(
    st.tuples(
        st.sampled_from([0.0, 0.004, 0.004, 0.1, 2.0]),  # dt: a resent step, normal, a jump
        st.tuples(finite, finite, finite),  # hand position [m]
        st.tuples(finite, finite, finite),  # momentum [N m s]
    ),
    min_size=1,
    max_size=40,
)


@SETTINGS
@given(controller_configs(), steps)
def test_the_control_law_is_the_same_doubles_as_its_reference(config, sequence):
    compiled = EndEffectorController(config)
    reference = EndEffectorController(config, compiled=False)
    stamp = 1.5
    for dt, x, h in sequence:
        stamp += dt
        last = reference._last  # the step this one starts from (the one before, if resent)
        base = reference._prev if last is not None and stamp == last.stamp else last
        law = compiled._native.step(stamp, x, h[1], base)
        assert tuple(law) == tuple(control_law(config, base, stamp, x, h[1]))
        a, b = compiled.update(stamp, x, h), reference.update(stamp, x, h)
        assert a.status == b.status and a.axes == b.axes
        assert np.array_equal(a.velocity, b.velocity) and a.trajectory_time == b.trajectory_time


# --------------------------------------------------------------------------- the plant's servos
@st.composite
def servo_cases(draw):
    """Servo tables of n joints (some arm, some implicit), an SPD upper-body mass block and a
    sequence of physics steps, each (q, qd, cmd) and whether the mass block is renewed first."""
    n = draw(st.integers(2, 12))
    positive = st.floats(0.0, 500.0)
    arm = draw(st.lists(st.integers(0, n - 1), min_size=1, max_size=n, unique=True))
    implicit = sorted(draw(st.lists(st.integers(0, n - 1), min_size=1, max_size=n, unique=True)))
    tables = dict(
        kp=draw(hnp.arrays(float, n, elements=positive)),
        q0=draw(hnp.arrays(float, n, elements=finite)),
        damping=draw(hnp.arrays(float, n, elements=st.floats(0.0, 200.0))),
        arm=arm,
        ki=draw(hnp.arrays(float, len(arm), elements=positive)),
        integral_limit=draw(hnp.arrays(float, len(arm), elements=st.floats(0.0, 0.2))),
        effort_limit=draw(hnp.arrays(float, n, elements=st.floats(1.0, 300.0))),
        implicit=implicit,
        dt=draw(st.sampled_from([0.001, 0.002, 0.01])),
    )
    u = len(implicit)
    steps = []
    for _ in range(draw(st.integers(1, 12))):
        a = draw(hnp.arrays(float, (u, u), elements=finite))
        mass = a @ a.T + draw(st.floats(1e-3, 2.0)) * np.eye(u)
        q = draw(hnp.arrays(float, n, elements=finite))
        qd = draw(hnp.arrays(float, n, elements=st.floats(-5.0, 5.0)))
        cmd = draw(hnp.arrays(float, len(arm), elements=st.floats(-2.0, 2.0)))
        steps.append((draw(st.booleans()), mass, q, qd, cmd))
    return tables, steps


@SETTINGS
@given(servo_cases())
def test_the_servos_equal_their_numpy_reference(case):
    tables, steps = case
    compiled, reference = native.ServoCore(**tables), ServoReference(**tables)
    assert np.array_equal(compiled.damping_eff, reference.damping_eff)
    damping = tables['damping']
    u = np.asarray(tables['implicit'])
    # Two backward-stable solves of (M_u + dt D) X = M_u agree within the rounding times the
    # matrix's condition number: 1e-12 of the damping scale, times that number.
    scale = max(1.0, damping.max())
    for renew, mass, q, qd, cmd in steps:
        if renew:
            compiled.set_mass_block(mass)
            reference.set_mass_block(mass)
            scale = max(1.0, damping.max()) * np.linalg.cond(
                mass + np.diag(tables['dt'] * damping[u])
            )
            assert close(compiled.damping_eff, reference.damping_eff, TOL * scale)
        tau_c, tau_r = np.empty(len(q)), np.empty(len(q))
        compiled.torque(q, qd, cmd, tau_c)
        reference.torque(q, qd, cmd, tau_r)
        error = np.abs(qd).sum() + np.abs(cmd).sum()  # bounds |e|_1
        assert close(tau_c, tau_r, TOL * (300.0 + scale * error))  # 300 N m: the effort scale
        assert close(compiled.integral, reference.integral)
        assert np.all(np.abs(tau_c) <= tables['effort_limit'])
        assert np.all(np.abs(compiled.integral) <= tables['integral_limit'])


def test_the_servos_integrators_restore_and_their_inputs_are_checked():
    tables = dict(
        kp=[1.0, 0.0],
        q0=[0.0, 0.0],
        damping=[2.0, 3.0],
        arm=[1],
        ki=[4.0],
        integral_limit=[0.1],
        effort_limit=[10.0, 10.0],
        implicit=[0, 1],
        dt=0.01,
    )
    servo = native.ServoCore(**tables)
    servo.integral = np.array([0.05])
    tau = np.empty(2)
    servo.torque(np.zeros(2), np.zeros(2), np.array([1.0]), tau)
    integral = 0.05 + 1.0 * 0.01  # restored, then one step of the error 1.0 rad/s
    assert servo.integral.tolist() == [integral]
    assert tau.tolist() == [0.0, 3.0 * 1.0 + 4.0 * integral]
    with pytest.raises(ValueError, match='singular'):
        servo.set_mass_block(np.array([[-0.02, 0.0], [0.0, 1.0]]))  # M_u + dt D = diag(0, 1.03)
    with pytest.raises(ValueError, match='cmd'):
        servo.torque(np.zeros(2), np.zeros(2), np.zeros(2), tau)
    with pytest.raises(ValueError, match='arm index'):
        native.ServoCore(**{**tables, 'arm': [2]})
    with pytest.raises(ValueError, match='one value per joint'):
        native.ServoCore(**{**tables, 'kp': [1.0]})


# --------------------------------------------------------------------------- momentum and hull
@st.composite
def bodies(draw):
    n = draw(st.integers(1, 16))
    quats = draw(
        hnp.arrays(float, (n, 4), elements=finite).filter(
            lambda a: np.all(np.linalg.norm(a, axis=1) > 0.1)
        )
    )
    rot = np.array(
        [matrix_from_pose((0.0, 0.0, 0.0), tuple(qt / np.linalg.norm(qt)))[:3, :3] for qt in quats]
    )
    vec = hnp.arrays(float, (n, 3), elements=st.floats(-3.0, 3.0))
    return dict(
        point=draw(hnp.arrays(float, 3, elements=finite)),
        mass=draw(hnp.arrays(float, n, elements=st.floats(0.0, 20.0))),
        inertia=draw(hnp.arrays(float, (n, 3), elements=st.floats(0.0, 1.0))),
        com=draw(vec),
        rot=rot,
        v=draw(vec),
        w=draw(vec),
    )


@SETTINGS
@given(bodies())
def test_the_momentum_equals_its_numpy_reference(b):
    assert close(native.momentum_about(**b), momentum_about(**b))


coordinate = st.one_of(st.sampled_from([0.0, -0.0, 0.1, -0.1]), st.floats(-1.0, 1.0))


@SETTINGS
@given(st.lists(st.tuples(coordinate, coordinate), min_size=0, max_size=24))
def test_the_support_hull_is_the_same_points_as_its_reference(points):
    xy = np.array(points, dtype=float).reshape(-1, 2)
    hull = native.convex_hull(xy)
    assert hull.shape == convex_hull(xy).shape and bool(np.all(hull == convex_hull(xy)))


# --------------------------------------------------------------------------- PyBullet's answers
@pytest.fixture(scope='module')
def bullet_world():
    from fuzzypi_sim.world import HumanoidWorld, WorldConfig

    world = HumanoidWorld(WorldConfig())
    world.reset()
    for _ in range(5):  # moving: velocities that are not zero
        world.step(np.full(len(world.velocity_limits), 0.3))
    yield world
    world.close()


def test_joint_and_link_states_become_the_same_doubles(bullet_world):
    import pybullet as pb

    w, c = bullet_world, bullet_world.client
    states = pb.getJointStates(w.body, w.joints.movable, physicsClientId=c)
    q, qd = np.empty(len(states)), np.empty(len(states))
    native.joint_state_columns(states, q, qd)
    assert q.tolist() == [s[0] for s in states] and qd.tolist() == [s[1] for s in states]
    links = pb.getLinkStates(
        w.body, w.upper_body_links, computeLinkVelocity=1, computeForwardKinematics=1,
        physicsClientId=c,
    )  # fmt: skip
    n = len(links)
    com, rot, v, omega = (np.empty((n, 3)), np.empty((n, 3, 3)), np.empty((n, 3)), np.empty((n, 3)))
    native.link_state_columns(links, com, rot, v, omega)
    assert com.tolist() == [list(s[0]) for s in links]
    assert rot.reshape(n, 9).tolist() == [list(pb.getMatrixFromQuaternion(s[1])) for s in links]
    assert v.tolist() == [list(s[6]) for s in links]
    assert omega.tolist() == [list(s[7]) for s in links]
    assert np.any(v != 0.0) and np.any(omega != 0.0)
    m = pb.calculateMassMatrix(w.body, q.tolist(), physicsClientId=c)
    u = w.joints.implicit + 6  # the upper body's rows and columns, after the base's 6 DoF
    assert u.tolist() == list(range(u[0], u[-1] + 1))
    block = np.empty((len(u), len(u)))
    native.square_block(m, int(u[0]), block)
    assert block.tolist() == np.array(m)[np.ix_(u, u)].tolist()


@SETTINGS
@given(st.tuples(finite, finite, finite, finite).filter(lambda q: sum(c * c for c in q) > 1e-6))
def test_the_rotation_of_a_quaternion_is_pybullets(quaternion):
    import pybullet as pb

    got = native.rotation_from_quaternion(np.array(quaternion))
    assert got.tolist() == list(pb.getMatrixFromQuaternion(quaternion))


def test_answers_of_the_wrong_shape_are_refused_by_name():
    q, qd = np.empty(2), np.empty(2)
    with pytest.raises(TypeError, match='joint states: expected a tuple or list'):
        native.joint_state_columns(3.0, q, qd)
    with pytest.raises(ValueError, match='joint states: expected at least 2 items'):
        native.joint_state_columns(((0.0, 0.0),), q, qd)
    with pytest.raises(TypeError):
        native.joint_state_columns((('a', 0.0), (0.0, 0.0)), q, qd)
    with pytest.raises(ValueError, match='qd'):
        native.joint_state_columns(((0.0, 0.0),) * 2, q, np.empty(3))
    with pytest.raises(ValueError, match='rows: expected at least 3 items'):
        native.square_block(((1.0, 2.0), (3.0, 4.0)), 1, np.empty((2, 2)))
