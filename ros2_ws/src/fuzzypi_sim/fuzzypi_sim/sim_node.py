"""``sim_node``: the PyBullet humanoid behind the driver contract (see fuzzypi_sim/README.md).

Parameters: those of :class:`fuzzypi_sim.driver.DriverParams` (mode, stop_after, ...), the shared
robot ones (urdf_path, base_link, ee_link, arm_joints, control_period) and every field of
:class:`fuzzypi_sim.world.WorldConfig` (physics_step, payload_mass, hold_gains.<joint>, ...), all
in config/sim.yaml. Run it with use_sim_time false: it is the clock.
"""

from __future__ import annotations

from dataclasses import fields

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node

from fuzzypi_sim.driver import run
from fuzzypi_sim.world import HumanoidWorld, WorldConfig

# The shared robot parameters come from config/robot.yaml; all others default to WorldConfig's.
_SCALARS = (
    'urdf_path',
    'ee_link',
    'physics_step',
    'payload_mass',
    'payload_radius',
    'friction',
    'solver_iterations',
    'settle_time',
    'gyro_noise',
    'accel_noise',
    'noise_seed',
    'fall_tilt',
    'fall_height',
)
_VECTORS = ('initial_arm', 'arm_kv', 'arm_ki', 'payload_offset')


def world_config(node: Node) -> WorldConfig:
    """Declare the world's parameters on ``node`` and build its config from them."""
    defaults = WorldConfig()
    d = node.declare_parameter
    # Dynamic typing: `-p payload_mass:=5` (an integer on the command line) is as good as 5.0.
    loose = ParameterDescriptor(dynamic_typing=True)
    values = {}
    for name in _SCALARS:
        default = getattr(defaults, name)
        values[name] = type(default)(d(name, default, loose).value)
    values.update({name: tuple(d(name, list(getattr(defaults, name))).value) for name in _VECTORS})
    values['arm_joints'] = tuple(node.get_parameter('arm_joints').value)
    values['base_link'] = node.get_parameter('base_link').value
    values['control_period'] = node.get_parameter('control_period').value
    values['hold_gains'] = {
        key: tuple(d(f'hold_gains.{key}', list(gains)).value)
        for key, gains in defaults.hold_gains.items()
    }
    values['joint_friction'] = {
        key: float(d(f'joint_friction.{key}', f).value)
        for key, f in defaults.joint_friction.items()
    }
    values['hold_posture'] = {
        joint: d(f'hold_posture.{joint}', q).value for joint, q in defaults.hold_posture.items()
    }
    known = {f.name for f in fields(WorldConfig)}
    return WorldConfig(**{k: v for k, v in values.items() if k in known})


def make_world(node: Node) -> HumanoidWorld:
    world = HumanoidWorld(world_config(node))
    c = world.config
    node.get_logger().info(
        f'PyBullet world: {c.urdf_path}, physics_step {c.physics_step} s x {c.physics_steps}, '
        f'payload {c.payload_mass} kg at {list(c.payload_offset)} m in {c.ee_link}'
    )
    return world


def main(args: list[str] | None = None) -> int:
    return run('sim_node', make_world, args)


if __name__ == '__main__':
    raise SystemExit(main())
