#!/usr/bin/env python3
"""Generate ``urdf/thor_rd.urdf``: a THOR-RD-like adult humanoid (REP-103: x forward, y left, z up).

Run ``python urdf/generate_thor_rd.py`` to rewrite the URDF beside this script, or
``python urdf/generate_thor_rd.py --check`` to fail if the committed file is stale.

The model: a floating base at the ``pelvis``; ``waist_yaw`` to the ``torso`` (the arm's base frame);
a fixed ``neck`` to the ``head``; two 7-DOF arms (shoulder pitch/roll/yaw, elbow pitch, wrist
yaw/roll/pitch) ending in fixed ``*_tool_flange`` frames; two 6-DOF legs (hip yaw/roll/pitch, knee
pitch, ankle pitch/roll) ending in box-shaped feet. About 1.75 m tall, about 67 kg, each arm 10 kg
(the paper's arm weight). Every link's inertia is that of its own solid primitive (box, cylinder
along z, or sphere) of the link's mass, so it is positive definite and meets the triangle
inequality by construction. The zero posture has the arms hanging straight down and the legs
straight. Sign conventions at the zero posture: a negative ``*_shoulder_pitch`` or
``*_elbow_pitch`` swings the arm forward (+x); a negative ``r_shoulder_roll`` raises the right arm
sideways (-y); a positive ``knee_pitch`` bends the knee.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path

HERE = Path(__file__).resolve().parent
OUTPUT = HERE / 'thor_rd.urdf'

AXES = {'x': (1.0, 0.0, 0.0), 'y': (0.0, 1.0, 0.0), 'z': (0.0, 0.0, 1.0)}


@dataclass(frozen=True)
class Shape:
    """A solid: ``box`` (size x, y, z), ``cylinder`` along z (radius, length) or ``sphere``."""

    kind: str
    size: tuple[float, ...]
    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def inertia(self, mass: float) -> tuple[float, float, float]:
        """Principal moments (ixx, iyy, izz) of a solid of ``mass`` about its centre [kg m^2]."""
        if self.kind == 'box':
            x, y, z = self.size
            return (
                mass * (y * y + z * z) / 12,
                mass * (x * x + z * z) / 12,
                mass * (x * x + y * y) / 12,
            )
        if self.kind == 'cylinder':
            r, h = self.size
            side = mass * (3 * r * r + h * h) / 12
            return (side, side, mass * r * r / 2)
        if self.kind == 'sphere':
            (r,) = self.size
            i = 2 * mass * r * r / 5
            return (i, i, i)
        raise ValueError(f'unknown shape kind {self.kind!r}')


@dataclass(frozen=True)
class Link:
    name: str
    mass: float
    shape: Shape


@dataclass(frozen=True)
class Joint:
    """A ``revolute`` or ``fixed`` joint; limits are (lower, upper, velocity, effort)."""

    name: str
    kind: str
    parent: str
    child: str
    xyz: tuple[float, float, float]
    axis: str = 'z'
    limits: tuple[float, float, float, float] | None = None


def _f(x: float) -> str:
    """Deterministic float text: 6 significant digits, no negative zero."""
    x = 0.0 if abs(x) < 1e-12 else x
    return f'{x:.6g}'


def _v(values: tuple[float, ...]) -> str:
    return ' '.join(_f(x) for x in values)


def leg(side: str) -> tuple[list[Link], list[Joint]]:
    """One 6-DOF leg; ``side`` is ``l`` (+y) or ``r`` (-y). Hip at 0.18 m below the pelvis origin,
    thigh and shin 0.38 m each, sole 0.08 m below the ankle axes: pelvis origin 1.02 m up."""
    s = 1.0 if side == 'l' else -1.0
    p = f'{side}_'
    links = [
        Link(p + 'hip_yaw_link', 1.0, Shape('cylinder', (0.05, 0.06), (0, 0, -0.03))),
        Link(p + 'hip_roll_link', 1.5, Shape('box', (0.10, 0.10, 0.08), (0, 0, -0.02))),
        Link(p + 'thigh', 5.0, Shape('cylinder', (0.06, 0.38), (0, 0, -0.19))),
        Link(p + 'shin', 3.0, Shape('cylinder', (0.05, 0.38), (0, 0, -0.19))),
        Link(p + 'ankle_link', 0.5, Shape('box', (0.06, 0.06, 0.06))),
        Link(p + 'foot', 1.2, Shape('box', (0.24, 0.12, 0.05), (0.03, 0, -0.055))),
    ]
    joints = [
        Joint(
            p + 'hip_yaw',
            'revolute',
            'pelvis',
            p + 'hip_yaw_link',
            (0, s * 0.10, -0.08),
            'z',
            (-0.8, 0.8, 5.0, 150.0),
        ),
        Joint(
            p + 'hip_roll',
            'revolute',
            p + 'hip_yaw_link',
            p + 'hip_roll_link',
            (0, 0, -0.06),
            'x',
            (-0.5, 0.5, 5.0, 250.0),
        ),
        Joint(
            p + 'hip_pitch',
            'revolute',
            p + 'hip_roll_link',
            p + 'thigh',
            (0, 0, -0.04),
            'y',
            (-2.0, 0.6, 5.0, 300.0),
        ),
        Joint(
            p + 'knee_pitch',
            'revolute',
            p + 'thigh',
            p + 'shin',
            (0, 0, -0.38),
            'y',
            (0.0, 2.4, 5.0, 300.0),
        ),
        Joint(
            p + 'ankle_pitch',
            'revolute',
            p + 'shin',
            p + 'ankle_link',
            (0, 0, -0.38),
            'y',
            (-1.0, 1.0, 5.0, 200.0),
        ),
        Joint(
            p + 'ankle_roll',
            'revolute',
            p + 'ankle_link',
            p + 'foot',
            (0, 0, 0),
            'x',
            (-0.5, 0.5, 5.0, 150.0),
        ),
    ]
    return links, joints


def arm(side: str) -> tuple[list[Link], list[Joint]]:
    """One 7-DOF arm of 10.05 kg; shoulder 0.22 m to the side and 0.34 m above the torso origin,
    upper arm 0.30 m (roll axis to elbow), forearm 0.26 m, wrist to tool flange 0.12 m."""
    s = 1.0 if side == 'l' else -1.0
    p = f'{side}_'
    links = [
        Link(p + 'shoulder_pitch_link', 1.5, Shape('box', (0.08, 0.08, 0.08), (0, s * 0.03, 0))),
        Link(p + 'shoulder_roll_link', 1.5, Shape('box', (0.08, 0.08, 0.08), (0, 0, -0.04))),
        Link(p + 'upper_arm', 2.5, Shape('cylinder', (0.045, 0.22), (0, 0, -0.11))),
        Link(p + 'elbow_link', 1.8, Shape('cylinder', (0.04, 0.12), (0, 0, -0.06))),
        Link(p + 'forearm', 1.2, Shape('cylinder', (0.035, 0.14), (0, 0, -0.07))),
        Link(p + 'wrist_roll_link', 0.8, Shape('box', (0.06, 0.06, 0.06))),
        Link(p + 'hand', 0.7, Shape('box', (0.05, 0.08, 0.10), (0, 0, -0.06))),
        Link(p + 'tool_flange', 0.05, Shape('cylinder', (0.03, 0.01), (0, 0, 0.005))),
    ]
    # Roll limits mirror: the right arm abducts with negative roll, the left with positive.
    roll = (-0.3, 2.0) if side == 'l' else (-2.0, 0.3)
    joints = [
        Joint(
            p + 'shoulder_pitch',
            'revolute',
            'torso',
            p + 'shoulder_pitch_link',
            (0, s * 0.22, 0.34),
            'y',
            (-3.0, 1.5, 2.5, 120.0),
        ),
        Joint(
            p + 'shoulder_roll',
            'revolute',
            p + 'shoulder_pitch_link',
            p + 'shoulder_roll_link',
            (0, s * 0.05, 0),
            'x',
            (*roll, 2.5, 120.0),
        ),
        Joint(
            p + 'shoulder_yaw',
            'revolute',
            p + 'shoulder_roll_link',
            p + 'upper_arm',
            (0, 0, -0.08),
            'z',
            (-2.0, 2.0, 3.0, 60.0),
        ),
        Joint(
            p + 'elbow_pitch',
            'revolute',
            p + 'upper_arm',
            p + 'elbow_link',
            (0, 0, -0.22),
            'y',
            (-2.4, 0.0, 3.0, 80.0),
        ),
        Joint(
            p + 'wrist_yaw',
            'revolute',
            p + 'elbow_link',
            p + 'forearm',
            (0, 0, -0.12),
            'z',
            (-2.5, 2.5, 4.0, 30.0),
        ),
        Joint(
            p + 'wrist_roll',
            'revolute',
            p + 'forearm',
            p + 'wrist_roll_link',
            (0, 0, -0.14),
            'x',
            (-1.5, 1.5, 4.0, 30.0),
        ),
        Joint(
            p + 'wrist_pitch',
            'revolute',
            p + 'wrist_roll_link',
            p + 'hand',
            (0, 0, 0),
            'y',
            (-1.5, 1.5, 4.0, 30.0),
        ),
        Joint(p + 'tool_flange_joint', 'fixed', p + 'hand', p + 'tool_flange', (0, 0, -0.12)),
    ]
    return links, joints


def robot() -> tuple[list[Link], list[Joint]]:
    """All links and joints, parents before children (the order PyBullet will number them)."""
    links = [
        Link('pelvis', 7.0, Shape('box', (0.20, 0.30, 0.14))),
        Link('torso', 12.0, Shape('box', (0.22, 0.34, 0.40), (0, 0, 0.20))),
        Link('head', 4.0, Shape('sphere', (0.11,), (0, 0, 0.11))),
    ]
    joints = [
        Joint(
            'waist_yaw', 'revolute', 'pelvis', 'torso', (0, 0, 0.08), 'z', (-1.0, 1.0, 2.0, 200.0)
        ),
        Joint('neck', 'fixed', 'torso', 'head', (0, 0, 0.42)),
    ]
    for part in (arm('r'), arm('l'), leg('l'), leg('r')):
        links += part[0]
        joints += part[1]
    return links, joints


def _geometry(shape: Shape) -> str:
    if shape.kind == 'box':
        return f'<box size="{_v(shape.size)}"/>'
    if shape.kind == 'cylinder':
        return f'<cylinder radius="{_f(shape.size[0])}" length="{_f(shape.size[1])}"/>'
    return f'<sphere radius="{_f(shape.size[0])}"/>'


def link_xml(link: Link) -> str:
    ixx, iyy, izz = link.shape.inertia(link.mass)
    origin = f'<origin xyz="{_v(link.shape.xyz)}" rpy="0 0 0"/>'
    geometry = _geometry(link.shape)
    return (
        f'  <link name="{link.name}">\n'
        f'    <inertial>\n      {origin}\n      <mass value="{_f(link.mass)}"/>\n'
        f'      <inertia ixx="{_f(ixx)}" ixy="0" ixz="0" iyy="{_f(iyy)}" iyz="0" '
        f'izz="{_f(izz)}"/>\n'
        f'    </inertial>\n'
        f'    <visual>\n      {origin}\n      <geometry>{geometry}</geometry>\n    </visual>\n'
        f'    <collision>\n      {origin}\n      <geometry>{geometry}</geometry>\n'
        f'    </collision>\n'
        f'  </link>\n'
    )


def joint_xml(joint: Joint) -> str:
    body = (
        f'    <parent link="{joint.parent}"/>\n    <child link="{joint.child}"/>\n'
        f'    <origin xyz="{_v(joint.xyz)}" rpy="0 0 0"/>\n'
    )
    if joint.kind == 'revolute':
        if joint.limits is None:
            raise ValueError(f'revolute joint {joint.name} has no limits')
        lower, upper, velocity, effort = joint.limits
        body += (
            f'    <axis xyz="{_v(AXES[joint.axis])}"/>\n'
            f'    <limit lower="{_f(lower)}" upper="{_f(upper)}" velocity="{_f(velocity)}" '
            f'effort="{_f(effort)}"/>\n'
        )
    return f'  <joint name="{joint.name}" type="{joint.kind}">\n{body}  </joint>\n'


def urdf_text() -> str:
    """The whole URDF document as text (deterministic: same text on every run)."""
    links, joints = robot()
    parts = [
        '<?xml version="1.0"?>\n',
        '<!-- Generated by urdf/generate_thor_rd.py; do not edit by hand. -->\n',
        '<robot name="thor_rd">\n',
    ]
    parts += [link_xml(link) for link in links]
    parts += [joint_xml(joint) for joint in joints]
    parts.append('</robot>\n')
    return ''.join(parts)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--check', action='store_true', help='fail if the URDF file is stale')
    parser.add_argument('--output', type=Path, default=OUTPUT)
    args = parser.parse_args(argv)
    text = urdf_text()
    if args.check:
        if not args.output.exists() or args.output.read_text() != text:
            print(f'{args.output} is stale: run python urdf/generate_thor_rd.py', file=sys.stderr)
            return 1
        return 0
    args.output.write_text(text)
    print(f'wrote {args.output}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
