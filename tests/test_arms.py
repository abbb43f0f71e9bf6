"""Any 7-DOF arm by configuration: a KUKA iiwa and a Franka Panda from pybullet_data.

Every arm here is only a folder of configuration files (``config/arms/<arm>/robot.yaml`` and
``sim.yaml``, with ``config/ik.yaml``, ``config/fuzzy_pi.yaml`` and the fixed-base overlay
``config/arms/fuzzy_pi.yaml``); nothing below names a link or a joint.

What is compared with PyBullet, and why that way: PyBullet's ``getLinkState`` link frame
(``worldLinkFramePosition/Orientation``) is single precision (it differs from our FK by ~1e-7 m),
but its centre-of-mass frame (``linkWorldPosition/Orientation``, Bullet's forward kinematics) and
the URDF inertial origin (``localInertialFramePosition/Orientation``) are double. The link frame
PyBullet's FK gives is therefore composed here, in double precision, as
``T_com @ inv(T_inertial)`` (base frame likewise from the base's centre-of-mass pose), and the
Jacobian is PyBullet's ``calculateJacobian`` at ``localPosition = 0`` (the ee link frame origin;
measured: that argument is in link-frame coordinates) in world = base axes, turned into the
space Jacobian with PyBullet's own end-effector position.
"""

from __future__ import annotations

import numpy as np
import pybullet as pb
import pytest
from fuzzypi_common.parameters import RobotParameters, parse
from fuzzypi_common.paths import resolve_path
from fuzzypi_common.stamps import period_ns
from fuzzypi_control.config import controller_step, ik_step
from fuzzypi_control.control_step import ControlStep
from fuzzypi_control.kinematics import matrix_from_pose
from fuzzypi_experiments.params import node_parameters
from fuzzypi_sim.arm_world import ArmWorld, ArmWorldConfig
from fuzzypi_sim.commands import Verdict, check_command
from fuzzypi_sim.errors import CommandError, ModelError, SimConfigError
from graph import ROOT, NodeProcess, wait_until

ARMS = ('iiwa', 'panda')
CONFIGURATIONS = 1000
TOLERANCE = 1e-9  # [m], [-] for rotation and Jacobian entries
REACH_DURATION = 5.0  # [s] config/arms/trajectory.yaml ends at 4.0 s


def files(arm: str) -> dict[str, tuple[str, ...]]:
    robot = f'config/arms/{arm}/robot.yaml'
    return {
        'arm_world': (robot, f'config/arms/{arm}/sim.yaml'),
        'ik_node': (robot, 'config/ik.yaml'),
        'fuzzy_pi_node': (robot, 'config/fuzzy_pi.yaml', 'config/arms/fuzzy_pi.yaml'),
    }


def robot_of(arm: str) -> RobotParameters:
    return parse(RobotParameters, node_parameters('ik_node', files(arm)['ik_node']), ValueError)


def link_frame(body: int, link: int, client: int) -> np.ndarray:
    """PyBullet's world pose of a link's URDF frame (-1: the base), in double precision."""
    if link < 0:
        com = pb.getBasePositionAndOrientation(body, physicsClientId=client)
    else:
        com = pb.getLinkState(body, link, computeForwardKinematics=True, physicsClientId=client)
    local = pb.getDynamicsInfo(body, link, physicsClientId=client)[3:5]
    return matrix_from_pose(com[0], com[1]) @ np.linalg.inv(matrix_from_pose(*local))


def joint_table(body: int, client: int) -> tuple[dict[str, int], dict[str, int], list[int]]:
    """(link name -> index, joint name -> index, movable joint indices) of a PyBullet body."""
    infos = [pb.getJointInfo(body, j, physicsClientId=client) for j in range(pb.getNumJoints(body))]
    links = {i[12].decode(): i[0] for i in infos}
    joints = {i[1].decode(): i[0] for i in infos}
    movable = [i[0] for i in infos if i[2] != pb.JOINT_FIXED]
    return links, joints, movable


@pytest.fixture(params=ARMS)
def arm(request) -> str:
    return request.param


def test_fk_and_space_jacobian_match_pybullet(arm):
    """Eq. 1 and eq. 4 of the arm the configuration names, against PyBullet on 1000 random
    configurations within the URDF limits: FK and space Jacobian within 1e-9."""
    robot = robot_of(arm)
    kin = ik_step(node_parameters('ik_node', files(arm)['ik_node'])).kinematics
    client = pb.connect(pb.DIRECT)
    try:
        body = pb.loadURDF(
            str(resolve_path(robot.urdf_path)), useFixedBase=True, physicsClientId=client
        )
        links, joints, movable = joint_table(body, client)
        arm_ids = [joints[j] for j in robot.arm_joints]
        columns = [movable.index(j) for j in arm_ids]
        ee = links[robot.ee_link]
        infos = [pb.getJointInfo(body, j, physicsClientId=client) for j in arm_ids]
        assert np.array_equal(kin.limits.lower, [i[8] for i in infos])
        assert np.array_equal(kin.limits.upper, [i[9] for i in infos])
        assert np.array_equal(kin.limits.velocity, [i[11] for i in infos])

        rng = np.random.default_rng(13)
        worst = dict.fromkeys(('position', 'rotation', 'space_jacobian', 'task_jacobian'), 0.0)
        zeros = [0.0] * len(movable)
        for _ in range(CONFIGURATIONS):
            q = rng.uniform(kin.limits.lower, kin.limits.upper)
            for j, v in zip(arm_ids, q, strict=True):
                pb.resetJointState(body, j, v, 0.0, physicsClientId=client)
            T_base = link_frame(body, -1, client)
            T_pb = np.linalg.inv(T_base) @ link_frame(body, ee, client)
            q_all = [pb.getJointState(body, j, physicsClientId=client)[0] for j in movable]
            lin, ang = pb.calculateJacobian(body, ee, [0.0, 0.0, 0.0], q_all, zeros, zeros)
            R_base = T_base[:3, :3].T  # world -> base axes (identity here, kept general)
            lin = R_base @ np.array(lin)[:, columns]
            ang = R_base @ np.array(ang)[:, columns]
            p = T_pb[:3, 3]
            Js_pb = np.vstack([ang, lin - np.cross(ang.T, p).T])  # [w; v], v at the base origin

            T, Js = kin.fk_and_jacobian(q)
            worst['position'] = max(worst['position'], np.abs(T[:3, 3] - p).max())
            worst['rotation'] = max(worst['rotation'], np.abs(T[:3, :3] - T_pb[:3, :3]).max())
            worst['space_jacobian'] = max(worst['space_jacobian'], np.abs(Js - Js_pb).max())
            Jt = kin.task_jacobian(q, full=True)
            worst['task_jacobian'] = max(
                worst['task_jacobian'], np.abs(Jt - np.vstack([lin, ang])).max()
            )
    finally:
        pb.disconnect(physicsClientId=client)
    print(
        f'\n{arm}: worst over {CONFIGURATIONS} configurations: '
        + ', '.join(f'{k} {v:.1e}' for k, v in worst.items())
    )
    assert all(v < TOLERANCE for v in worst.values()), worst


def make_world(arm: str, **overrides) -> ArmWorld:
    return ArmWorld.from_parameters(
        node_parameters('arm_world', files(arm)['arm_world'], overrides)
    )


def test_arm_world_servos_the_arm_and_reports_its_fixed_base(arm):
    robot = robot_of(arm)
    kin = ik_step(node_parameters('ik_node', files(arm)['ik_node'])).kinematics
    with make_world(arm) as world, make_world(arm) as twin:
        s = world.state()
        q0 = s.position_of(robot.arm_joints)
        assert np.array_equal(
            q0,
            ArmWorldConfig.from_parameters(
                node_parameters('arm_world', files(arm)['arm_world'])
            ).initial_arm,
        )
        # The fixed base is where PyBullet has the root link; no balance, nothing to fall.
        T_base = link_frame(world.body, -1, world.client)
        assert np.allclose(s.torso_position, T_base[:3, 3], rtol=0, atol=1e-15)
        assert np.allclose(
            matrix_from_pose(s.torso_position, s.torso_orientation), T_base, atol=1e-15
        )
        assert not s.angular_momentum.any() and not s.fallen
        assert np.allclose(s.imu_linear_acceleration, [0.0, 0.0, 9.81], atol=0.01)

        # A constant command on every joint: the velocity servos track it, gravity and all.
        cmd = 0.2 * world.velocity_limits * np.resize([1.0, -1.0], len(robot.arm_joints))
        for _ in range(50):
            s = world.step(cmd)
            t = twin.step(cmd)
        qd = s.velocities[[s.joint_names.index(j) for j in robot.arm_joints]]
        assert np.allclose(qd, cmd, rtol=0, atol=1e-3 * np.abs(cmd).max()), (qd, cmd)
        assert np.abs(s.efforts).max() > 0.1  # the servos really work against gravity
        moved = s.position_of(robot.arm_joints) - q0
        # Effort-limited from rest (the heaviest joints take a few steps to get up to speed).
        assert np.allclose(moved, cmd * 50 * robot.control_period, rtol=0.1, atol=0)
        # Same commands, same states (a fresh world each).
        assert np.array_equal(s.positions, t.positions)
        assert np.array_equal(s.velocities, t.velocities)
        # The end effector the controller computes from the reported joints is PyBullet's.
        links, _, _ = joint_table(world.body, world.client)
        T_ee = link_frame(world.body, links[robot.ee_link], world.client)
        T = kin.fk_world(
            s.position_of(robot.arm_joints), matrix_from_pose(s.torso_position, s.torso_orientation)
        )
        assert np.abs(T - T_ee).max() < TOLERANCE

        # Beyond the limit: clamped to it. Wrong length or non-finite: refused, never applied.
        s = world.step(10.0 * world.velocity_limits)
        qd = s.velocities[[s.joint_names.index(j) for j in robot.arm_joints]]
        assert np.all(np.abs(qd) <= world.velocity_limits * (1 + 1e-3))
        before = world.state().positions
        with pytest.raises(CommandError, match='7 values'):
            world.step([0.0] * 6)
        with pytest.raises(CommandError, match='finite'):
            world.step([float('nan')] + [0.0] * 6)
        assert np.array_equal(world.state().positions, before)

        state0 = world.reset()
        assert state0.step == 0 and np.array_equal(state0.position_of(robot.arm_joints), q0)


def test_arm_world_names_what_is_wrong(arm):
    robot = robot_of(arm)
    far = [10.0] + [0.0] * 6
    with pytest.raises(SimConfigError, match=f'initial_arm: .*{robot.arm_joints[0]} 10'):
        make_world(arm, initial_arm=far)
    with pytest.raises(SimConfigError, match='initial_arm: 6 values'):
        make_world(arm, initial_arm=[0.0] * 6)
    with pytest.raises(SimConfigError, match=r'physics_step: 0\.003'):
        make_world(arm, physics_step=0.003)
    with pytest.raises(ModelError, match=f'base_link: {robot.ee_link!r} is not the root'):
        make_world(arm, base_link=robot.ee_link)
    with pytest.raises(ModelError, match="ee_link: 'nowhere'"):
        make_world(arm, ee_link='nowhere')
    with pytest.raises(ModelError, match=r"arm_joints: \['nothing'\]"):
        make_world(arm, arm_joints=[*robot.arm_joints[:6], 'nothing'])
    with pytest.raises(ModelError, match=r'urdf_path: .*no_such'):
        make_world(arm, urdf_path='pybullet_data://no_such/robot.urdf')


def reach(arm: str, mode: str, duration: float = REACH_DURATION) -> dict[str, np.ndarray]:
    """The arm's reach in closed loop, one control step as the batch runner runs the humanoid's:
    the world's state k, stamped k * control_period, through ``ControlStep`` (IKStep ->
    ControllerStep -> IKStep), its joint velocities through ``check_command`` into the world.
    It ends as a lockstep graph with ``stop_after: duration`` does: the state of ``duration`` is
    the last, answered but not stepped. Per state: the controller's axes, the plant's joints
    (``positions``, ``velocities``, ``efforts``, every movable joint) and the answer (``qdot``)."""
    f = files(arm)
    ik = node_parameters('ik_node', f['ik_node'])
    ctl = node_parameters('fuzzy_pi_node', f['fuzzy_pi_node'], {'mode': mode})
    control = ControlStep(ik_step(ik), controller_step(ctl))
    keys = ('desired', 'measured', 'kp', 'ki', 'refused', 'positions', 'velocities', 'efforts')
    rows: dict[str, list] = {k: [] for k in (*keys, 'qdot')}
    verdicts = []
    with make_world(arm) as world:
        period = period_ns(world.robot.control_period)
        state, k = world.state(), 0
        while True:
            stamp = k * period
            result = control.step(
                stamp,
                state.joint_names,
                [float(v) for v in state.positions],
                [float(v) for v in state.torso_position],
                [float(v) for v in state.torso_orientation],
                [float(v) for v in state.angular_momentum],
            )
            axes = result.output.axes
            rows['desired'].append([a.desired for a in axes])
            rows['measured'].append([a.measured for a in axes])
            rows['kp'].append([a.kp for a in axes])
            rows['ki'].append([a.ki for a in axes])
            rows['refused'].append(result.answer.reason is not None)
            rows['positions'].append(state.positions)
            rows['velocities'].append(state.velocities)
            rows['efforts'].append(state.efforts)
            rows['qdot'].append(result.answer.qdot)
            if stamp >= period_ns(duration):
                break
            check = check_command(result.answer.qdot, world.velocity_limits)
            verdicts.append(check.verdict)
            state = world.step(check.velocities)
            k += 1
        links, _, _ = joint_table(world.body, world.client)
        T_ee = link_frame(world.body, links[world.robot.ee_link], world.client)
    out = {k: np.array(v) for k, v in rows.items()}
    out['error'] = out['desired'] - out['measured']
    out['verdicts'] = np.array(verdicts)
    out['pybullet_ee'] = T_ee[:3, 3]
    out['joint_names'] = np.array(world.joint_names)
    return out


# Mean |desired - measured| per axis [m] over the 5 s run, measured (x/y/z): PI 0.0197/0.0085/
# 0.0235, Fuzzy-PI 0.0121/0.0085/0.0185 on the iiwa and 0.0121/0.0085/0.0186 on the Panda. The
# servos track their commands, so the lag is the controller's and both arms show it alike.
# Bounds about 25 % above.
MEAN_ERROR_BOUND = {'pi': (0.025, 0.011, 0.030), 'fuzzy_pi': (0.016, 0.011, 0.024)}


@pytest.fixture(scope='module')
def reaches() -> dict[tuple[str, str], dict[str, np.ndarray]]:
    return {(arm, mode): reach(arm, mode) for arm in ARMS for mode in ('pi', 'fuzzy_pi')}


@pytest.mark.parametrize('mode', ['pi', 'fuzzy_pi'])
def test_closed_loop_reach_tracks_the_trajectory(arm, mode, reaches):
    run = reaches[arm, mode]
    mean = np.abs(run['error']).mean(axis=0)
    print(f'\n{arm} {mode}: mean |error| x/y/z = ' + '/'.join(f'{v:.4f}' for v in mean) + ' m')
    assert np.all(mean < MEAN_ERROR_BOUND[mode]), mean
    assert not run['refused'].any()
    assert not np.isin(run['verdicts'], [Verdict.CLAMPED, Verdict.WRONG_LENGTH]).any()
    travelled = run['measured'][-1] - run['measured'][0]
    assert np.linalg.norm(travelled) > 0.2  # the 0.25 m reach and lift really happened
    # What the controller measured (FK of the reported joints) is where PyBullet has the flange.
    assert np.abs(run['measured'][-1] - run['pybullet_ee']).max() < TOLERANCE


def test_fuzzy_pi_schedules_its_gains_and_lags_less_than_the_pi(arm, reaches):
    """With the momentum input held at ZO the X and Z gains are scheduled on the error alone:
    they leave the PI's (Table 1's PL column raises them) and the lag shrinks on X and Z."""
    pi, fuzzy = reaches[arm, 'pi'], reaches[arm, 'fuzzy_pi']
    assert np.all(pi['kp'] == pi['kp'][0]) and np.all(pi['ki'] == pi['ki'][0])
    for axis in (0, 2):
        assert fuzzy['kp'][:, axis].max() > 1.5 * pi['kp'][0, axis]
        assert np.abs(fuzzy['error'][:, axis]).mean() < 0.9 * np.abs(pi['error'][:, axis]).mean()
    assert np.all(fuzzy['kp'][:, 1] == pi['kp'][0, 1])  # Y keeps its fixed gains (paper)


@pytest.mark.graph
def test_the_nodes_start_on_an_arm_from_its_configuration_files(arm):
    """ik_node and fuzzy_pi_node as real processes with the arm's files: the chain and the
    fixed-base trajectory they report are the configured ones."""
    robot = robot_of(arm)
    f = files(arm)
    nodes = [
        ('ik_node', f['ik_node'], f'IK on {robot.base_link} -> {robot.ee_link} (7 joints)'),
        ('fuzzy_pi_node', f['fuzzy_pi_node'], 'trajectory 4.00 s'),
    ]
    for executable, params, expected in nodes:
        args = ['--ros-args'] + [a for p in params for a in ('--params-file', str(ROOT / p))]
        with NodeProcess('fuzzypi_control', executable, args) as node:
            wait_until(
                lambda n=node, e=expected: e in n.output(), 30.0, f'{executable}: {expected}'
            )
            assert node.proc.poll() is None and 'cannot start' not in node.output()
