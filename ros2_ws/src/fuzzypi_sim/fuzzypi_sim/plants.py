"""The plants a driver node can step, by configuration (no ROS here).

``sim_node``'s ``plant`` parameter (:data:`PLANTS`) picks the kind:

* ``humanoid`` (the default, config/sim.yaml): :func:`humanoid_world`, on the engine that
  ``WorldConfig.engine`` names (config/sim.yaml's ``engine``): ``pybullet``
  (:class:`~fuzzypi_sim.world.HumanoidWorld`, the default) or ``mujoco``
  (:class:`~fuzzypi_sim.mujoco_world.MujocoWorld`).
* ``arm`` (config/arms/<arm>/sim.yaml): :func:`arm_world`, a fixed-base arm on PyBullet
  (:class:`~fuzzypi_sim.arm_world.ArmWorld`).

Each plant's module is imported only when a plant of it is built, so a process that runs one
never loads the others' engines.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from fuzzypi_sim.config import WorldConfig
from fuzzypi_sim.settle_cache import SettleCache

if TYPE_CHECKING:
    from fuzzypi_sim.arm_world import ArmWorld
    from fuzzypi_sim.mujoco_world import MujocoWorld
    from fuzzypi_sim.world import HumanoidWorld

PLANTS = ('humanoid', 'arm')  # sim_node's ``plant`` parameter


def humanoid_world(
    config: WorldConfig, settle_cache: SettleCache | None = None
) -> HumanoidWorld | MujocoWorld:
    """A new plant of ``config`` on ``config.engine``, in its settled stance (step 0)."""
    if config.engine == 'mujoco':
        from fuzzypi_sim.mujoco_world import MujocoWorld

        return MujocoWorld(config, settle_cache)
    from fuzzypi_sim.world import HumanoidWorld

    return HumanoidWorld(config, settle_cache)


def arm_world(values: Mapping[str, Any]) -> ArmWorld:
    """A new fixed-base arm of flat parameters (config/arms/<arm>/robot.yaml + sim.yaml: the
    fields of ``RobotParameters`` and ``ArmWorldConfig``), at rest in its start posture (step 0)."""
    from fuzzypi_sim.arm_world import ArmWorld

    return ArmWorld.from_parameters(values)
