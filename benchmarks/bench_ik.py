"""One full IK step (FK + Jacobian + SVD pseudoinverse + null-space JLA term, eq. 1-7) on our PoE
code beside the same step whose FK/Jacobian come from Pinocchio, in one run.

Both steps share everything after the Jacobian (the same numpy SVD, gains and projector), so the
ratio isolates the kinematics. Pinocchio gets the arm alone (``buildReducedModel`` with every other
joint locked), from the same URDF. Also reported: the kinematics alone, and ``IKSolver.solve``
with all its checks (singularity probe, limits), which has no Pinocchio twin.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import yaml
from fuzzypi_control.ik import (
    IKConfig,
    IKSolver,
    _jla_gradient,
    _mid_and_inverse_range,
    damped_inverse_gains,
    null_space_basis_rows,
)
from fuzzypi_control.kinematics import ArmKinematics

from benchmarks.common import ROOT, BenchResult, median_us


def _robot() -> dict:
    return yaml.safe_load((ROOT / 'config' / 'robot.yaml').read_text())['/**']['ros__parameters']


def _pinocchio_arm(urdf: Path, base: str, ee: str, joints: list[str]):
    full = pin.buildModelFromUrdf(str(urdf))
    lock = [full.getJointId(n) for n in full.names[1:] if n not in joints]
    model = pin.buildReducedModel(full, lock, pin.neutral(full))
    data = model.createData()
    idx_q = [model.joints[model.getJointId(n)].idx_q for n in joints]
    return model, data, model.getFrameId(base), model.getFrameId(ee), idx_q


def run() -> list[BenchResult]:
    r = _robot()
    urdf = ROOT / r['urdf_path']
    joints = list(r['arm_joints'])
    kin = ArmKinematics.from_urdf(urdf, r['base_link'], r['ee_link'], joints)
    model, data, base_id, ee_id, idx_q = _pinocchio_arm(urdf, r['base_link'], r['ee_link'], joints)
    cfg = IKConfig()
    mid, inv_rng = _mid_and_inverse_range(kin.limits.lower, kin.limits.upper)
    sim = yaml.safe_load((ROOT / 'config/sim.yaml').read_text())['/**']['ros__parameters']
    q = np.array(sim['initial_arm'])  # where every run starts
    x = np.array([0.05, -0.02, 0.03])
    qp = pin.neutral(model)
    qp[idx_q] = q

    def resolve(J):
        U, s, Vt = np.linalg.svd(J, full_matrices=False)
        g = damped_inverse_gains(s, cfg.singular_value_threshold, cfg.damping)
        qdot = Vt.T @ (g * (U.T @ x))
        grad = _jla_gradient(q, mid, inv_rng, cfg.jla_p)
        Vr = null_space_basis_rows(s, Vt)
        return qdot + cfg.jla_gain * (grad - Vr.T @ (Vr @ grad))

    def ours_kin():
        return kin.fk_and_task_jacobian(q, check=False)

    def pin_kin():
        pin.computeJointJacobians(model, data, qp)
        pin.updateFramePlacements(model, data)
        R = data.oMf[base_id].rotation.T  # world -> base (torso) axes
        J = pin.getFrameJacobian(model, data, ee_id, pin.LOCAL_WORLD_ALIGNED)[:3, idx_q]
        return R @ J

    def ours_step():
        return resolve(ours_kin()[1])

    def pin_step():
        return resolve(pin_kin())

    # Same answer first, or the timing means nothing.
    err = float(np.abs(ours_step() - pin_step()).max())
    if err > 1e-10:
        raise RuntimeError(f'PoE and Pinocchio IK steps differ by {err:.3g} rad/s')
    solver = IKSolver(kin, cfg)
    t_step, t_pin_step = median_us(ours_step), median_us(pin_step)
    t_kin, t_pin_kin = median_us(ours_kin), median_us(pin_kin)
    t_solve = median_us(lambda: solver.solve(q, x, r['control_period']))
    note = f'7-DOF {urdf.name}, position task; answers agree to {err:.1e} rad/s'
    return [
        BenchResult(
            'ik_step_fk_jacobian_pinv_nullspace',
            t_step,
            'us',
            'pinocchio-based step',
            t_pin_step,
            'within 3x of pinocchio and < 50 us',
            note,
        ),
        BenchResult(
            'ik_fk_and_position_jacobian',
            t_kin,
            'us',
            'pinocchio FK+Jacobian',
            t_pin_kin,
            '',
            'kinematics only (PoE: batched Rodrigues, then the products of eq. 1)',
        ),
        BenchResult(
            'ik_solver_solve_full',
            t_solve,
            'us',
            note='IKSolver.solve with input '
            'checks, singularity test and limit enforcement (no peer)',
        ),
    ]


if __name__ == '__main__':
    for res in run():
        print(res.as_dict())
