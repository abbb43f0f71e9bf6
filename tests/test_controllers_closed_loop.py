"""The controller core closing the loop in-process on the real plant: PyBullet humanoid + IK.

No ROS: HumanoidWorld (fuzzypi_sim.world) -> FK -> EndEffectorController -> IKSolver -> world,
the 10 s reach with the 5 kg tool, once per mode. It checks what the tuned rule base
(config/fuzzy_rules.yaml) was tuned for: the gains really are scheduled, they do not ring at
the control rate (the limit cycle the s_dot low-pass removes), and the Fuzzy-PI tracks Z better
than the PI after 6 s (the paper's Table 2 claim) with Y unchanged (fixed gains in both).
"""

from __future__ import annotations

from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest
import yaml

pytestmark = pytest.mark.slow
ROOT = Path(__file__).resolve().parents[1]
STEPS = 2500  # 10 s at 4 ms


def ros_params(name: str, node: str) -> dict:
    data = yaml.safe_load((ROOT / 'config' / name).read_text())
    out: dict = {}
    for section in ('/**', node):
        out.update((data.get(section) or {}).get('ros__parameters') or {})
    return out


def run(mode: str, payload: float) -> np.ndarray:
    pb = pytest.importorskip('pybullet')
    from fuzzypi_control.config import config_from_parameters
    from fuzzypi_control.controllers import EndEffectorController
    from fuzzypi_control.ik import IKConfig, IKSolver
    from fuzzypi_control.kinematics import ArmKinematics
    from fuzzypi_sim.world import HumanoidWorld, WorldConfig

    robot = ros_params('robot.yaml', 'sim_node')
    urdf = str(ROOT / robot['urdf_path'])
    kin = ArmKinematics.from_urdf(urdf, robot['base_link'], robot['ee_link'], robot['arm_joints'])
    solver = IKSolver(kin, IKConfig.from_mapping(ros_params('ik.yaml', 'ik_node')))
    params = ros_params('fuzzy_pi.yaml', 'fuzzy_pi_node')
    params.update(
        mode=mode,
        rules_path=str(ROOT / params['rules_path']),
        trajectory_path=str(ROOT / params['trajectory_path']),
    )
    ctrl = EndEffectorController(config_from_parameters(params))
    known = {f.name for f in fields(WorldConfig)}
    sim = {
        k: tuple(v) if isinstance(v, list) else v
        for k, v in ros_params('sim.yaml', 'sim_node').items()
        if k in known
    }
    sim.update(payload_mass=payload, urdf_path=urdf)
    rows = []
    with HumanoidWorld(WorldConfig(**sim)) as world:
        s = world.state()
        for _ in range(STEPS):
            q = s.position_of(robot['arm_joints'])
            R = np.array(pb.getMatrixFromQuaternion(s.torso_orientation)).reshape(3, 3)
            p_world = R @ kin.fk(q)[:3, 3] + s.torso_position
            out = ctrl.update(s.time, p_world, s.angular_momentum)
            assert out.accepted
            rows.append([s.time, *out.desired, *p_world, out.axes[0].kp, out.axes[2].kp])
            s = world.step(solver.solve(q, R.T @ out.velocity, 0.004).qdot)
            assert not s.fallen
    return np.array(rows)


def late_deviation(r: np.ndarray) -> np.ndarray:
    late = r[:, 0] >= 6.0
    return np.abs(r[late, 1:4] - r[late, 4:7]).mean(axis=0)


def chatter(gain: np.ndarray) -> float:
    """Fraction of steps where the gain jumps > 0.01 and jumps back the next step."""
    d = np.diff(gain)
    return float(np.mean((d[1:] * d[:-1] < 0) & (np.abs(d[1:]) > 0.01) & (np.abs(d[:-1]) > 0.01)))


def test_fuzzy_pi_schedules_smooth_gains_and_beats_pi_in_z_with_the_tool():
    pi, fz = run('pi', 5.0), run('fuzzy_pi', 5.0)
    dev_pi, dev_fz = late_deviation(pi), late_deviation(fz)
    print(f'mean |deviation| after 6 s, 5 kg: PI {dev_pi.round(5)}, Fuzzy-PI {dev_fz.round(5)}')
    assert np.all(pi[:, 7:9] == 1.0)
    assert np.ptp(fz[:, 7]) > 0.3 and np.ptp(fz[:, 8]) > 0.3  # Kp_x and Kp_z are scheduled
    assert chatter(fz[:, 7]) < 0.01 and chatter(fz[:, 8]) < 0.01
    assert dev_fz[2] < 0.9 * dev_pi[2]  # Z: the axis the paper's fuzzy gains help most
    assert dev_fz[0] < 1.05 * dev_pi[0]
    assert dev_fz[1] == pytest.approx(dev_pi[1], rel=0.2)  # Y: fixed gains in both modes
    assert np.all(late_deviation(fz) < 0.05)
