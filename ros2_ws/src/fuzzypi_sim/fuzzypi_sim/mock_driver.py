"""``mock_driver``: the driver contract with ideal kinematics and no physics.

Same topics, timing modes, reset service and command checks as ``sim_node``; the plant is
:class:`fuzzypi_sim.kinematic.KinematicArm` (q += q_dot dt, clamped to limits; torso upright and
still; momentum of the arm motion from the rigid-body model). Parameters: the driver ones, the
shared robot ones, and initial_arm, payload_mass, payload_offset, payload_radius, torso_position.
"""

from __future__ import annotations

from rclpy.node import Node

from fuzzypi_sim.driver import run
from fuzzypi_sim.kinematic import KinematicArm, KinematicConfig
from fuzzypi_sim.parameters import declare_number


def kinematic_config(node: Node) -> KinematicConfig:
    """Declare the mock plant's parameters on ``node`` and build its config from them."""
    defaults = KinematicConfig()
    d = node.declare_parameter
    return KinematicConfig(
        urdf_path=d('urdf_path', defaults.urdf_path).value,
        base_link=node.get_parameter('base_link').value,
        ee_link=d('ee_link', defaults.ee_link).value,
        arm_joints=tuple(node.get_parameter('arm_joints').value),
        control_period=node.get_parameter('control_period').value,
        initial_arm=tuple(d('initial_arm', list(defaults.initial_arm)).value),
        payload_mass=declare_number(node, 'payload_mass', defaults.payload_mass),
        payload_offset=tuple(d('payload_offset', list(defaults.payload_offset)).value),
        payload_radius=declare_number(node, 'payload_radius', defaults.payload_radius),
        torso_position=tuple(d('torso_position', list(defaults.torso_position)).value),
    )


def main(args: list[str] | None = None) -> int:
    return run('mock_driver', lambda node: KinematicArm(kinematic_config(node)), args)


if __name__ == '__main__':
    raise SystemExit(main())
