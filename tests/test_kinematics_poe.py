"""PoE kinematics (paper eq. 1-4) against Modern Robotics and PyBullet on >= 1000 configurations."""

from __future__ import annotations

import math
from pathlib import Path

import modern_robotics as mr
import numpy as np
import pybullet as pb
import pytest
import yaml
from fuzzypi_control.kinematics import (
    ArmKinematics,
    KinematicsError,
    matrix_from_pose,
    pose_from_matrix,
    space_to_point_jacobian,
)
from fuzzypi_control.lie import (
    Adjoint,
    FKinSpace,
    JacobianBody,
    JacobianSpace,
    MatrixExp3,
    MatrixExp6,
    TransInv,
)

ROOT = Path(__file__).resolve().parents[1]
TEST_ARM = ROOT / 'tests' / 'data' / 'seven_dof_arm.urdf'
ROBOT = yaml.safe_load((ROOT / 'config' / 'robot.yaml').read_text())['/**']['ros__parameters']
THOR = ROOT / ROBOT['urdf_path']
N_CONFIGS = 1000

MODELS = [
    pytest.param(TEST_ARM, id='seven_dof_test_arm'),
    pytest.param(
        THOR,
        id='thor_rd',
        marks=pytest.mark.skipif(
            not THOR.is_file(), reason=f'{ROBOT["urdf_path"]} not written yet'
        ),
    ),
]


def load(path: Path) -> ArmKinematics:
    return ArmKinematics.from_urdf(path, ROBOT['base_link'], ROBOT['ee_link'], ROBOT['arm_joints'])


def random_configs(kin: ArmKinematics, count: int, seed: int = 7) -> np.ndarray:
    lo = np.where(np.isfinite(kin.limits.lower), kin.limits.lower, -math.pi)
    hi = np.where(np.isfinite(kin.limits.upper), kin.limits.upper, math.pi)
    return np.random.default_rng(seed).uniform(lo, hi, size=(count, kin.n))


@pytest.mark.parametrize('path', MODELS)
def test_fk_and_jacobian_match_modern_robotics(path):
    kin = load(path)
    worst_T = worst_J = worst_Jb = 0.0
    for q in random_configs(kin, N_CONFIGS):
        T, Js = kin.fk_and_jacobian(q)
        worst_T = max(worst_T, np.abs(T - mr.FKinSpace(kin.M, kin.Slist, q)).max())
        worst_J = max(worst_J, np.abs(Js - mr.JacobianSpace(kin.Slist, q)).max())
        Blist = mr.Adjoint(mr.TransInv(kin.M)) @ kin.Slist
        worst_Jb = max(worst_Jb, np.abs(kin.jacobian_body(q) - mr.JacobianBody(Blist, q)).max())
    assert worst_T <= 1e-12
    assert worst_J <= 1e-12
    assert worst_Jb <= 1e-12


class Bullet:
    """The same URDF in PyBullet (fixed base, DIRECT), read back torso-relative."""

    def __init__(self, path: Path, base_link: str, ee_link: str, joints: list[str]) -> None:
        self.cid = pb.connect(pb.DIRECT)
        self.body = pb.loadURDF(str(path), useFixedBase=True, physicsClientId=self.cid)
        self.link_index = {pb.getBodyInfo(self.body, physicsClientId=self.cid)[0].decode(): -1}
        self.joint_index, self.dof_index, dof = {}, {}, 0
        for j in range(pb.getNumJoints(self.body, physicsClientId=self.cid)):
            info = pb.getJointInfo(self.body, j, physicsClientId=self.cid)
            self.link_index[info[12].decode()] = j
            self.joint_index[info[1].decode()] = j
            if info[2] != pb.JOINT_FIXED:
                self.dof_index[info[1].decode()] = dof
                dof += 1
        self.ndof = dof
        self.base = self.link_index[base_link]
        self.ee = self.link_index[ee_link]
        self.arm = [self.joint_index[name] for name in joints]
        self.arm_dofs = [self.dof_index[name] for name in joints]

    def link_frame(self, link: int) -> np.ndarray:
        if link == -1:
            pos, orn = pb.getBasePositionAndOrientation(self.body, physicsClientId=self.cid)
            dyn = pb.getDynamicsInfo(self.body, -1, physicsClientId=self.cid)
            return matrix_from_pose(pos, orn) @ TransInv(matrix_from_pose(dyn[3], dyn[4]))
        st = pb.getLinkState(
            self.body, link, computeForwardKinematics=True, physicsClientId=self.cid
        )
        # st[4:6] (worldLinkFrame) come back in single precision; the centre-of-mass pose
        # st[0:2] and the local inertial frame st[2:4] are exact, so compose those.
        return matrix_from_pose(st[0], st[1]) @ TransInv(matrix_from_pose(st[2], st[3]))

    def set_q(self, q) -> list[float]:
        for j, v in zip(self.arm, q, strict=True):
            pb.resetJointState(self.body, j, float(v), physicsClientId=self.cid)
        all_q = [0.0] * self.ndof
        for d, v in zip(self.arm_dofs, q, strict=True):
            all_q[d] = float(v)
        return all_q

    def fk_and_jacobian(self, q) -> tuple[np.ndarray, np.ndarray]:
        all_q = self.set_q(q)
        T_wb = self.link_frame(self.base)
        T_we = self.link_frame(self.ee)
        # Measured with this pybullet (3.2.7): the point is given in the URDF link frame (the
        # docs say centre-of-mass frame; [0, 0, 0] matches the link origin, the COM offset not).
        lin, ang = pb.calculateJacobian(
            self.body,
            self.ee,
            [0.0, 0.0, 0.0],
            all_q,
            [0.0] * self.ndof,
            [0.0] * self.ndof,
            physicsClientId=self.cid,
        )
        J = np.vstack([np.array(lin)[:, self.arm_dofs], np.array(ang)[:, self.arm_dofs]])
        R = T_wb[:3, :3].T  # world -> base (torso) axes; the fixed base does not move
        return TransInv(T_wb) @ T_we, np.vstack([R @ J[:3], R @ J[3:]])

    def close(self) -> None:
        pb.disconnect(self.cid)


@pytest.mark.parametrize('path', MODELS)
def test_fk_and_jacobian_match_pybullet(path):
    kin = load(path)
    bullet = Bullet(path, ROBOT['base_link'], ROBOT['ee_link'], ROBOT['arm_joints'])
    try:
        worst_p = worst_R = worst_J = 0.0
        for q in random_configs(kin, N_CONFIGS, seed=11):
            T_ref, J_ref = bullet.fk_and_jacobian(q)
            T, J = kin.fk_and_task_jacobian(q, full=True)
            worst_p = max(worst_p, np.abs(T[:3, 3] - T_ref[:3, 3]).max())
            worst_R = max(worst_R, np.abs(T[:3, :3] - T_ref[:3, :3]).max())
            worst_J = max(worst_J, np.abs(J - J_ref).max())
    finally:
        bullet.close()
    assert worst_p <= 1e-9, f'position error {worst_p:.3g} m'
    assert worst_R <= 1e-9, f'rotation error {worst_R:.3g}'
    assert worst_J <= 1e-9, f'Jacobian error {worst_J:.3g}'


def test_free_functions_match_modern_robotics():
    rng = np.random.default_rng(3)
    for _ in range(200):
        w = rng.normal(size=3)
        w /= np.linalg.norm(w)
        v = rng.normal(size=3)
        theta = rng.uniform(-4, 4)
        S = np.concatenate([w, v])
        assert np.allclose(MatrixExp6(S, theta), mr.MatrixExp6(mr.VecTose3(S * theta)), atol=1e-12)
        assert np.allclose(MatrixExp3(w, theta), mr.MatrixExp3(mr.VecToso3(w * theta)), atol=1e-12)
        T = mr.MatrixExp6(mr.VecTose3(S * theta))
        assert np.allclose(Adjoint(T), mr.Adjoint(T), atol=1e-12)
        assert np.allclose(TransInv(T) @ T, np.eye(4), atol=1e-12)
    # Prismatic screw (w = 0): a pure translation.
    assert np.allclose(MatrixExp6(np.array([0, 0, 0, 0, 0, 1.0]), 0.3)[:3, 3], [0, 0, 0.3])


def test_module_functions_agree_with_fast_path():
    kin = load(TEST_ARM)
    for q in random_configs(kin, 50, seed=5):
        assert np.allclose(FKinSpace(kin.M, kin.Slist, q), kin.fk(q), atol=1e-12)
        assert np.allclose(JacobianSpace(kin.Slist, q), kin.jacobian_space(q), atol=1e-12)
        assert np.allclose(JacobianBody(kin.Slist, kin.M, q), kin.jacobian_body(q), atol=1e-12)


def test_task_jacobian_is_the_derivative_of_fk():
    """Central differences of FK reproduce [p_dot; w] (the ROS-order task Jacobian)."""
    kin = load(TEST_ARM)
    h = 1e-6
    for q in random_configs(kin, 20, seed=9):
        J = kin.task_jacobian(q, full=True)
        T0 = kin.fk(q)
        for i in range(kin.n):
            dq = np.zeros(kin.n)
            dq[i] = h
            Tp, Tm = kin.fk(q + dq), kin.fk(q - dq)
            p_dot = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)
            W = (Tp[:3, :3] - Tm[:3, :3]) / (2 * h) @ T0[:3, :3].T
            w = np.array([W[2, 1], W[0, 2], W[1, 0]])
            assert np.allclose(J[:3, i], p_dot, atol=1e-8)
            assert np.allclose(J[3:, i], w, atol=1e-8)
        assert np.allclose(space_to_point_jacobian(kin.jacobian_space(q), T0[:3, 3]), J, atol=1e-12)
        assert np.array_equal(kin.task_jacobian(q), J[:3])


def test_world_position_uses_the_torso_pose():
    kin = load(TEST_ARM)
    q = random_configs(kin, 1)[0]
    T_wt = matrix_from_pose([0.1, -0.2, 0.9], [0.0, 0.0, math.sin(0.25), math.cos(0.25)])
    expected = (T_wt @ kin.fk(q))[:3, 3]
    assert np.allclose(kin.ee_position_world(q, T_wt), expected, atol=1e-15)
    pos, quat = pose_from_matrix(T_wt)
    assert np.allclose(matrix_from_pose(pos, quat), T_wt, atol=1e-15)


def test_bad_models_and_arguments_fail_loudly():
    with pytest.raises(KinematicsError, match='does not exist'):
        ArmKinematics.from_urdf(ROOT / 'tests' / 'data' / 'missing.urdf', 'torso', 'x')
    with pytest.raises(KinematicsError, match='not a link'):
        ArmKinematics.from_urdf(TEST_ARM, 'torso', 'no_such_link')
    with pytest.raises(KinematicsError, match='not below'):
        ArmKinematics.from_urdf(TEST_ARM, 'head', 'r_tool_flange')
    with pytest.raises(KinematicsError, match='do not match'):
        ArmKinematics.from_urdf(TEST_ARM, 'torso', 'r_tool_flange', ROBOT['arm_joints'][::-1])
    kin = load(TEST_ARM)
    with pytest.raises(KinematicsError, match='expected \\(7,\\)'):
        kin.fk(np.zeros(6))
    with pytest.raises(KinematicsError, match='not finite'):
        kin.fk([0, 0, math.nan, 0, 0, 0, 0])
    with pytest.raises(KinematicsError, match='not a rotation'):
        matrix_from_pose([0, 0, 0], [0, 0, 0, 0])


def test_world_jacobian_is_the_base_jacobian_moved_by_the_torso_pose():
    kin = load(TEST_ARM)
    T_wt = matrix_from_pose([0.3, 0.1, 1.0], [0.1, -0.2, 0.3, 0.9])
    for q in random_configs(kin, 20, seed=13):
        Js = mr.JacobianSpace(kin.Slist, q)
        assert np.allclose(kin.jacobian_world(q, T_wt), mr.Adjoint(T_wt) @ Js, atol=1e-12)
        assert np.allclose(
            kin.fk_world(q, T_wt), T_wt @ mr.FKinSpace(kin.M, kin.Slist, q), atol=1e-12
        )
