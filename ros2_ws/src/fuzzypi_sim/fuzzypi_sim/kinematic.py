"""The mock plant: ideal kinematic integration of the arm, no physics (no ROS in this module).

What ros2_control's mock hardware does for a velocity interface: the arm joints move exactly as
commanded, ``q += q_dot * dt`` per control period, clamped to the joint limits (a clamped joint
reports the velocity it really had, i.e. less). Every other joint stays at its initial posture,
the torso stays upright and still at ``torso_position``. The IMU reads gravity only.

The upper-body angular momentum is computed exactly as the physics world defines it (torso
subtree, about the torso origin, world-aligned axes; see :mod:`fuzzypi_sim.momentum`) by summing the
Pinocchio body momenta of the rigid-body model for the joint velocities of the last period. Since
the torso does not move, it is the momentum of the arm motion alone.

Same API as :class:`fuzzypi_sim.world.HumanoidWorld`: ``reset()``, ``step(q_dot)``, ``state()``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from fuzzypi_sim.config import (
    ARM_JOINTS,
    DEFAULT_HOLD_POSTURE,
    GRAVITY,
    WorldConfig,
    finite_tuple,
)
from fuzzypi_sim.errors import CommandError, ModelError, SimConfigError
from fuzzypi_sim.model import model_urdf_text
from fuzzypi_sim.state import WorldState


@dataclass(frozen=True)
class KinematicConfig:
    """Parameters of the mock plant (a subset of :class:`~fuzzypi_sim.config.WorldConfig`)."""

    urdf_path: str = 'urdf/thor_rd.urdf'
    control_period: float = 0.004
    arm_joints: tuple[str, ...] = ARM_JOINTS
    base_link: str = 'torso'
    ee_link: str = 'r_tool_flange'
    initial_arm: tuple[float, ...] = WorldConfig.initial_arm
    hold_posture: Mapping[str, float] = field(default_factory=lambda: dict(DEFAULT_HOLD_POSTURE))
    payload_mass: float = 0.0
    payload_offset: tuple[float, float, float] = (0.0, 0.0, -0.05)
    payload_radius: float = 0.05
    # Where the torso origin stands (the physics world's settled stance, rounded) [m].
    torso_position: tuple[float, float, float] = (0.0, 0.0, 1.09)

    def __post_init__(self) -> None:
        if not (self.control_period > 0 and math.isfinite(self.control_period)):
            raise SimConfigError(f'control_period must be > 0, got {self.control_period}')
        if len(self.initial_arm) != len(self.arm_joints):
            raise SimConfigError(
                f'initial_arm has {len(self.initial_arm)} values for {len(self.arm_joints)} joints'
            )
        if not (self.payload_mass >= 0 and math.isfinite(self.payload_mass)):
            raise SimConfigError(f'payload_mass must be >= 0 kg, got {self.payload_mass}')
        if not self.payload_radius > 0:
            raise SimConfigError(f'payload_radius must be > 0, got {self.payload_radius}')
        n = len(self.arm_joints)
        object.__setattr__(self, 'initial_arm', finite_tuple(self.initial_arm, n, 'initial_arm'))
        for name in ('payload_offset', 'torso_position'):
            object.__setattr__(self, name, finite_tuple(getattr(self, name), 3, name))


class KinematicArm:
    """Ideal kinematic driver plant; see the module docstring."""

    def __init__(self, config: KinematicConfig) -> None:
        self.config = config
        text = model_urdf_text(config)  # same loading rules (and payload) as the physics world
        self.model = pin.buildModelFromXML(text)
        self.data = self.model.createData()
        names = list(self.model.names)[1:]
        for name in (*config.arm_joints, *config.hold_posture):
            if name not in names:
                raise ModelError(f'joint {name!r} is not in {config.urdf_path}')
        if not self.model.existFrame(config.base_link):
            raise ModelError(f'link {config.base_link!r} is not in {config.urdf_path}')
        self.joint_names = tuple(names)
        self._arm_q = np.array(
            [self.model.joints[self.model.getJointId(n)].idx_q for n in config.arm_joints]
        )
        self.velocity_limits = self.model.velocityLimit[self._arm_q]
        self.effort_limits = self.model.effortLimit
        self._lower = self.model.lowerPositionLimit[self._arm_q]
        self._upper = self.model.upperPositionLimit[self._arm_q]
        self._q0 = np.zeros(self.model.nq)
        for name, q in config.hold_posture.items():
            self._q0[self.model.joints[self.model.getJointId(name)].idx_q] = q
        self._q0[self._arm_q] = config.initial_arm
        if np.any(self._q0[self._arm_q] < self._lower) or np.any(
            self._q0[self._arm_q] > self._upper
        ):
            raise SimConfigError('initial_arm outside the arm joint limits')
        self._torso_frame = self.model.getFrameId(config.base_link)
        self._upper_body = list(
            self.model.subtrees[self.model.frames[self._torso_frame].parentJoint]
        )
        self.reset()

    def reset(self) -> WorldState:
        self._q = self._q0.copy()
        self._v = np.zeros(self.model.nv)
        self._step = 0
        return self.state()

    def prepare_step(self) -> None:
        """Nothing to prepare: a step needs only its command."""

    def step(self, arm_velocity_command) -> WorldState:
        cmd = np.asarray(arm_velocity_command, dtype=float)
        if cmd.shape != (len(self._arm_q),) or not np.all(np.isfinite(cmd)):
            raise CommandError(f'arm command must be {len(self._arm_q)} finite values, got {cmd}')
        cmd = np.clip(cmd, -self.velocity_limits, self.velocity_limits)
        dt = self.config.control_period
        old = self._q[self._arm_q]
        new = np.clip(old + cmd * dt, self._lower, self._upper)
        self._q[self._arm_q] = new
        self._v = np.zeros(self.model.nv)
        self._v[self._arm_q] = (new - old) / dt  # revolute joints only: idx_q == idx_v
        self._step += 1
        return self.state()

    def upper_body_momentum(self) -> np.ndarray:
        """Torso-subtree angular momentum about the torso origin, world axes [N m s]."""
        m, d = self.model, self.data
        pin.forwardKinematics(m, d, self._q, self._v)
        pin.updateFramePlacement(m, d, self._torso_frame)
        h = np.zeros(6)
        for jid in self._upper_body:
            h += d.oMi[jid].act(m.inertias[jid] * d.v[jid]).vector
        origin = d.oMf[self._torso_frame].translation
        return h[3:] - np.cross(origin, h[:3])

    def state(self) -> WorldState:
        return WorldState(
            step=self._step,
            time=self._step * self.config.control_period,
            joint_names=self.joint_names,
            positions=self._q.copy(),
            velocities=self._v.copy(),
            efforts=np.zeros(self.model.nv),
            torso_position=np.array(self.config.torso_position, dtype=float),
            torso_orientation=np.array([0.0, 0.0, 0.0, 1.0]),
            imu_angular_velocity=np.zeros(3),
            imu_linear_acceleration=np.array([0.0, 0.0, GRAVITY]),
            angular_momentum=self.upper_body_momentum(),
            fallen=False,
        )

    def __str__(self) -> str:
        return (
            f'kinematic mock plant: {self.config.urdf_path}, payload {self.config.payload_mass} kg'
        )

    def close(self) -> None:
        """Nothing to release; the same interface as the physics world."""
