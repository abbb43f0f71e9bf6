"""The THOR-RD-like humanoid model: generator and file agree, and the model is physically sound."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
import yourdfpy

ROOT = Path(__file__).resolve().parents[1]
URDF = ROOT / 'urdf' / 'thor_rd.urdf'
ROBOT_YAML = ROOT / 'config' / 'robot.yaml'


def _generator():
    spec = importlib.util.spec_from_file_location(
        'generate_thor_rd', ROOT / 'urdf' / 'generate_thor_rd.py'
    )
    module = importlib.util.module_from_spec(spec)
    sys.modules['generate_thor_rd'] = module
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope='module')
def model() -> yourdfpy.URDF:
    return yourdfpy.URDF.load(str(URDF), load_meshes=False, build_scene_graph=True)


@pytest.fixture(scope='module')
def robot_params() -> dict:
    return yaml.safe_load(ROBOT_YAML.read_text())['/**']['ros__parameters']


def test_committed_urdf_is_what_the_generator_writes():
    assert URDF.read_text() == _generator().urdf_text()


def test_generator_check_flags_a_stale_file(tmp_path):
    gen = _generator()
    stale = tmp_path / 'thor_rd.urdf'
    stale.write_text(gen.urdf_text().replace('r_elbow_pitch', 'r_elbow'))
    assert gen.main(['--check', '--output', str(stale)]) == 1
    assert gen.main(['--output', str(stale)]) == 0
    assert gen.main(['--check', '--output', str(stale)]) == 0


def test_every_inertia_is_physically_consistent(model):
    for link in model.robot.links:
        assert link.inertial is not None, link.name
        assert link.inertial.mass > 0, link.name
        eig = np.linalg.eigvalsh(link.inertial.inertia)
        assert np.all(eig > 0), f'{link.name}: inertia not positive definite {eig}'
        a, b, c = eig
        assert a + b >= c and b + c >= a and a + c >= b, f'{link.name}: triangle inequality'


def test_mass_and_height_are_those_of_an_adult_humanoid(model):
    masses = {link.name: link.inertial.mass for link in model.robot.links}
    assert 55.0 <= sum(masses.values()) <= 70.0
    for side in ('r', 'l'):
        arm = [
            n
            for n in masses
            if n.startswith(f'{side}_')
            and not any(
                n.startswith(f'{side}_{leg}') for leg in ('hip', 'thigh', 'shin', 'ankle', 'foot')
            )
        ]
        assert 9.5 <= sum(masses[n] for n in arm) <= 10.5, arm
    # Standing height at the zero posture: sole of the foot to the top of the head.
    head = model.get_transform('head', 'l_foot')[2, 3] + 0.11 + 0.11  # head centre + radius
    sole = -0.055 - 0.025  # foot box centre below the ankle minus half its height
    assert 1.70 <= head - sole <= 1.80


def test_right_arm_is_a_serial_chain_of_the_configured_joints(model, robot_params):
    chain = []
    link = robot_params['ee_link']
    parents = {j.child: j for j in model.robot.joints}
    while link != robot_params['base_link']:
        joint = parents[link]
        if joint.type != 'fixed':
            chain.append(joint.name)
        link = joint.parent
    assert list(reversed(chain)) == robot_params['arm_joints']


def test_every_movable_joint_has_limits(model):
    movable = [j for j in model.robot.joints if j.type != 'fixed']
    assert len(movable) == 1 + 2 * 7 + 2 * 6  # waist, two arms, two legs
    for joint in movable:
        assert joint.type == 'revolute', joint.name
        lim = joint.limit
        assert lim.lower < lim.upper and lim.velocity > 0 and lim.effort > 0, joint.name
        assert np.isclose(np.linalg.norm(joint.axis), 1.0), joint.name


def test_feet_collide_as_boxes_and_every_link_has_a_collision(model):
    for link in model.robot.links:
        assert link.collisions, link.name
    for side in ('l', 'r'):
        foot = model.link_map[f'{side}_foot']
        assert foot.collisions[0].geometry.box is not None


def test_rep103_arm_forward_swing_is_negative_pitch(model):
    q = dict.fromkeys(model.actuated_joint_names, 0.0)
    model.update_cfg(q)
    hanging = model.get_transform('r_tool_flange', 'torso')[:3, 3]
    model.update_cfg({**q, 'r_shoulder_pitch': -np.pi / 2})
    forward = model.get_transform('r_tool_flange', 'torso')[:3, 3]
    # Shoulder 0.34 m above the torso origin, arm 0.68 m long: hangs to -0.34, swings to +x.
    assert np.isclose(hanging[2], -0.34) and abs(hanging[0]) < 1e-9
    assert np.isclose(forward[0], 0.68) and np.isclose(forward[2], 0.34)
    assert hanging[1] < -0.2  # the right arm is on the -y side
