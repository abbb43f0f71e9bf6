"""What a plant is and what it reports: :class:`Plant` and :class:`WorldState` (no ROS, no physics).

The humanoid on PyBullet (:class:`~fuzzypi_sim.world.HumanoidWorld`) and on MuJoCo
(:class:`~fuzzypi_sim.mujoco_world.MujocoWorld`), the fixed-base arm
(:class:`~fuzzypi_sim.arm_world.ArmWorld`) and the kinematic
:class:`~fuzzypi_sim.kinematic.KinematicArm` all satisfy :class:`Plant`: a driver node steps
any of them and publishes the :class:`WorldState` it returns.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from fuzzypi_common.frames import torso_pitch


@dataclass(frozen=True)
class WorldState:
    """One snapshot, all in SI units; world frame is REP-103 (x forward, y left, z up)."""

    step: int  # control step k
    time: float  # sim time t_k = k * control_period [s]
    joint_names: tuple[str, ...]  # every movable joint, model order
    positions: np.ndarray  # [rad]
    velocities: np.ndarray  # [rad/s]
    efforts: np.ndarray  # torque applied in the last physics step [N m]
    torso_position: np.ndarray  # torso link frame origin in world [m]
    torso_orientation: np.ndarray  # quaternion (x, y, z, w), torso frame in world
    imu_angular_velocity: np.ndarray  # torso angular velocity in the torso frame [rad/s]
    imu_linear_acceleration: np.ndarray  # specific force in the torso frame [m/s^2]
    angular_momentum: np.ndarray  # upper body about the torso origin, world axes [N m s]
    fallen: bool
    # What the plant knows beyond the driver contract's sensors (None: a plant without it).
    # ``positions`` are what the encoders report (with the realism's noise and quantisation);
    # ``true_positions`` the joints' physical positions.
    true_positions: np.ndarray | None = None  # [rad]
    ee_position: np.ndarray | None = None  # end-effector link frame origin in world [m]
    # Balance: the centre of pressure of all ground contacts (world, on the ground, NaN without
    # contact), the support polygon (the convex hull of the soles of the feet in contact, world
    # x-y, counter-clockwise, (0, 2) with no foot down) and each foot's normal force [N].
    cop: np.ndarray | None = None  # (3,) [m]
    support_polygon: np.ndarray | None = None  # (K, 2) [m]
    foot_forces: np.ndarray | None = None  # (feet,) [N]
    # The torso's twist, the truth: its origin's velocity and its angular velocity, world axes
    # (None: a base that does not move, the kinematic and fixed-base plants).
    torso_velocity: np.ndarray | None = None  # [m/s]
    torso_angular_velocity: np.ndarray | None = None  # [rad/s]

    @property
    def torso_twist(self) -> tuple[np.ndarray, np.ndarray]:
        """(linear [m/s], angular [rad/s]) of the torso frame, world axes; zero for a still one."""
        zero = np.zeros(3)
        v, w = self.torso_velocity, self.torso_angular_velocity
        return (zero if v is None else v), (zero if w is None else w)

    @property
    def torso_pitch(self) -> float:
        """Forward lean of the torso [rad]: :func:`fuzzypi_common.frames.torso_pitch`."""
        x, y, z, w = (float(c) for c in self.torso_orientation)
        return float(torso_pitch(x, y, z, w))

    def position_of(self, names: Sequence[str]) -> np.ndarray:
        index = {n: i for i, n in enumerate(self.joint_names)}
        return self.positions[[index[n] for n in names]]


class Plant(Protocol):
    """What a driver node steps: one control period per :meth:`step`."""

    joint_names: tuple[str, ...]
    velocity_limits: np.ndarray  # of the arm joints, arm_joints order [rad/s]

    def reset(self) -> WorldState: ...
    def step(self, arm_velocity_command: np.ndarray) -> WorldState: ...
    def prepare_step(self) -> None:
        """Do now what the next :meth:`step` needs before its command (a lockstep driver calls
        it while the controllers compute); :meth:`step` does it itself when nobody did."""

    def state(self) -> WorldState: ...
    def close(self) -> None: ...
