"""``sim_node``: a simulated robot behind the driver contract (see fuzzypi_sim/README.md).

Parameters: those of :class:`fuzzypi_sim.driver_core.DriverParams` (mode, stop_after, ...), the
shared robot ones (urdf_path, base_link, ee_link, arm_joints, control_period), ``plant`` (the
kind of robot, :data:`fuzzypi_sim.plants.PLANTS`) and the plant's own:

* ``plant: humanoid`` (the default; config/robot.yaml + config/sim.yaml): every field of
  :class:`fuzzypi_sim.config.WorldConfig` (engine, physics_step, payload_mass,
  hold_gains.<joint>, mujoco.<option>, ...). ``engine`` picks the physics: PyBullet's (the
  default) or MuJoCo's (:func:`fuzzypi_sim.plants.humanoid_world`).
* ``plant: arm`` (config/arms/<arm>/robot.yaml + config/arms/<arm>/sim.yaml, which sets it): a
  fixed-base arm, every field of :class:`fuzzypi_sim.arm_world.ArmWorldConfig` (initial_arm,
  physics_step, solver_iterations; :func:`fuzzypi_sim.plants.arm_world`).

Run it with use_sim_time false: it is the clock.
"""

from __future__ import annotations

from dataclasses import fields
from typing import Any

from fuzzypi_common.parameters import RobotParameters, declare
from rclpy.node import Node

from fuzzypi_sim.config import (
    PARAMETER_MAPS,
    PARAMETER_SCALARS,
    PARAMETER_VECTORS,
    MujocoOptions,
    WorldConfig,
)
from fuzzypi_sim.driver import run
from fuzzypi_sim.errors import SimConfigError
from fuzzypi_sim.parameters import LOOSE
from fuzzypi_sim.plants import PLANTS, arm_world, humanoid_world
from fuzzypi_sim.state import Plant


def world_config(node: Node) -> WorldConfig:
    """Declare the world's parameters on ``node`` (defaults: WorldConfig's; the shared robot ones
    come from config/robot.yaml) and build its config with WorldConfig.from_parameters."""
    defaults = WorldConfig()
    d = node.declare_parameter
    # Dynamic typing: `-p payload_mass:=5` (an integer on the command line) is as good as 5.0;
    # WorldConfig.from_parameters converts each value and names the key of a bad one.
    values = {name: d(name, getattr(defaults, name), LOOSE).value for name in PARAMETER_SCALARS}
    values.update(
        {name: d(name, list(getattr(defaults, name))).value for name in PARAMETER_VECTORS}
    )
    for name in PARAMETER_MAPS:
        for key, default in getattr(defaults, name).items():
            default = list(default) if isinstance(default, tuple) else default
            values[f'{name}.{key}'] = d(f'{name}.{key}', default).value
    for f in fields(MujocoOptions):
        default = getattr(defaults.mujoco, f.name)
        default = list(default) if isinstance(default, tuple) else default
        values[f'mujoco.{f.name}'] = d(f'mujoco.{f.name}', default, LOOSE).value
    for name in ('arm_joints', 'base_link', 'control_period'):
        values[name] = node.get_parameter(name).value
    return WorldConfig.from_parameters(values)


def arm_parameters(node: Node) -> dict[str, Any]:
    """Declare the fixed-base arm's parameters on ``node`` (the robot's, RobotParameters, and the
    world's, ArmWorldConfig: their defaults, none for a required one) and return their values,
    for ArmWorld.from_parameters (which names the key of a missing or bad one)."""
    from fuzzypi_sim.arm_world import ArmWorldConfig  # PyBullet's: loaded for an arm only

    return {**declare(node, RobotParameters), **declare(node, ArmWorldConfig)}


def make_world(node: Node) -> Plant:
    """The plant of the node's parameters: the kind its ``plant`` parameter names, the humanoid
    on the engine its ``engine`` parameter names."""
    plant = node.declare_parameter('plant', PLANTS[0]).value
    if plant == 'arm':
        return arm_world(arm_parameters(node))
    if plant != 'humanoid':
        raise SimConfigError(f'plant must be one of {list(PLANTS)}, got {plant!r}')
    return humanoid_world(world_config(node))


def main(args: list[str] | None = None) -> int:
    return run('sim_node', make_world, args)


if __name__ == '__main__':
    raise SystemExit(main())
