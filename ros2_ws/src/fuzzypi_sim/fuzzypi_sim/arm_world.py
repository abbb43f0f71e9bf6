"""A fixed-base arm in PyBullet: any serial arm of a URDF, by configuration (no ROS here).

The plant for an arm bolted to the world (a KUKA iiwa, a Franka Panda, ...), with the same
``reset / step / state`` interface as :class:`~fuzzypi_sim.world.HumanoidWorld`, so the control
step (``fuzzypi_control.control_step.ControlStep``) drives either unchanged, and a
:class:`~fuzzypi_sim.state.Plant`, so ``sim_node`` drives it over DDS (``plant: arm``, which
config/arms/<arm>/sim.yaml sets; :func:`fuzzypi_sim.plants.arm_world`)::

    # values: config/arms/<arm>/robot.yaml + sim.yaml, flat (fuzzypi_experiments.params)
    with ArmWorld.from_parameters(values) as world:
        s = world.state()                # step 0
        s = world.step(q_dot)            # one control period; q_dot [rad/s], arm_joints order

Nothing here knows which robot it is: the URDF, the chain and the start posture come from the
parameters. What a fixed base changes against the humanoid:

* ``base_link`` must be the URDF's root link; it is fixed at the world origin, so the reported
  "torso" pose (the arm's base, what ``/torso/pose`` carries) is constant, the IMU reads gravity
  only and never turns.
* No balance: the upper-body angular momentum of the driver contract is the humanoid's, and
  here it is reported as zero. A controller on this plant holds its momentum input at ZO
  (``fuzzy_pi_node`` ``momentum_input: none``); the PI never reads it. Nothing ever falls.
  No feet either: no centre of pressure, no support polygon (``WorldState.cop`` and
  ``support_polygon`` None, so a driver publishes no ``/support/*``), and no torso twist.

Physics: PyBullet DIRECT, gravity, fixed ``physics_step``, no link damping, no self-collision,
inertias from the URDF. Every arm joint is velocity-servoed by PyBullet's velocity motor (an
implicit velocity constraint) with the URDF effort limit as its maximum torque, so a joint
tracks its command unless gravity and inertia need more than that torque. Every other movable
joint (a gripper's fingers) is held still the same way. Commands beyond a joint's URDF velocity
limit are clamped, a wrong length or a non-finite value raises ``CommandError``. The same
configuration and commands give bit-identical states.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pybullet as pb
from fuzzypi_common.parameters import RobotParameters, param, parse
from fuzzypi_common.paths import resolve_path

from fuzzypi_sim.bullet import PhysicsClient
from fuzzypi_sim.config import GRAVITY
from fuzzypi_sim.errors import ModelError, SimConfigError
from fuzzypi_sim.model import arm_command
from fuzzypi_sim.state import WorldState

PACKAGE = 'fuzzypi_sim'


@dataclass(frozen=True)
class ArmWorldConfig:
    """The arm world's own parameters (config/arms/<arm>/sim.yaml); the robot's are
    ``RobotParameters`` (config/arms/<arm>/robot.yaml)."""

    initial_arm: tuple[float, ...] = param(doc='start posture, arm_joints order [rad]')
    physics_step: float = param(0.001, 'fixed physics step [s]', above=0.0)
    solver_iterations: int = param(50, "Bullet's constraint solver iterations", minimum=1)

    @classmethod
    def from_parameters(cls, values: Mapping[str, Any]) -> ArmWorldConfig:
        return parse(cls, values, SimConfigError)


class ArmWorld(PhysicsClient):
    """The fixed-base arm plant; see the module docstring."""

    def __init__(self, robot: RobotParameters, config: ArmWorldConfig) -> None:
        steps = robot.control_period / config.physics_step
        if abs(steps - round(steps)) > 1e-9 or round(steps) < 1:
            raise SimConfigError(
                f'physics_step: {config.physics_step} s does not divide control_period '
                f'{robot.control_period} s'
            )
        if len(config.initial_arm) != len(robot.arm_joints):
            raise SimConfigError(
                f'initial_arm: {len(config.initial_arm)} values for {len(robot.arm_joints)} '
                f'arm_joints'
            )
        self.robot, self.config = robot, config
        self.physics_steps = round(steps)
        self._path = resolve_path(robot.urdf_path, PACKAGE)
        if not self._path.is_file():
            raise ModelError(f'urdf_path: {self._path} does not exist')
        super().__init__()

    @classmethod
    def from_parameters(cls, values: Mapping[str, Any]) -> ArmWorld:
        """The world of flat parameters: the robot's (robot.yaml) and the world's (sim.yaml)."""
        robot = parse(RobotParameters, values, SimConfigError)
        return cls(robot, ArmWorldConfig.from_parameters(values))

    def reset(self) -> WorldState:
        """A fresh world with the arm in ``initial_arm``, at rest; the state of step 0."""
        cfg = self.config
        c = self.fresh_physics(cfg.physics_step, cfg.solver_iterations)
        try:
            self.body = pb.loadURDF(
                str(self._path),
                [0, 0, 0],
                [0, 0, 0, 1],
                useFixedBase=True,
                flags=pb.URDF_USE_INERTIA_FROM_FILE,
                physicsClientId=c,
            )
        except pb.error as exc:
            raise ModelError(f'urdf_path: PyBullet cannot load {self._path}: {exc}') from exc
        self._read_model()
        self.set_undamped_links(self.body)
        for j, q in zip(self._arm, self.config.initial_arm, strict=True):
            pb.resetJointState(self.body, j, q, 0.0, physicsClientId=c)
        self._step = 0
        self._command(np.zeros(len(self._arm)))
        self._base_position, self._base_orientation = self._root_frame()
        return self.state()

    def _root_frame(self) -> tuple[np.ndarray, np.ndarray]:
        """The root link frame in world, ``T_com @ inv(T_inertial)``: PyBullet's base pose is the
        centre-of-mass frame. Composed here in double precision (PyBullet's own
        ``multiplyTransforms`` / ``invertTransform`` are single precision)."""
        c = self._client
        com, orn = pb.getBasePositionAndOrientation(self.body, physicsClientId=c)
        local_p, local_q = pb.getDynamicsInfo(self.body, -1, physicsClientId=c)[3:5]
        x, y, z, w = local_q
        q = _quaternion_product(np.array(orn), np.array([-x, -y, -z, w]))
        R = np.array(pb.getMatrixFromQuaternion(q.tolist())).reshape(3, 3)
        return np.array(com) - R @ np.array(local_p), q

    def _read_model(self) -> None:
        robot, c = self.robot, self._client
        base = pb.getBodyInfo(self.body, physicsClientId=c)[0].decode()
        if robot.base_link != base:
            raise ModelError(
                f'base_link: {robot.base_link!r} is not the root link {base!r} of '
                f'{self._path.name} (a fixed-base arm is mounted by its root)'
            )
        infos = [
            pb.getJointInfo(self.body, j, physicsClientId=c)
            for j in range(pb.getNumJoints(self.body, physicsClientId=c))
        ]
        links = {i[12].decode() for i in infos}
        if robot.ee_link not in links:
            raise ModelError(f'ee_link: {robot.ee_link!r} is not a link of {self._path.name}')
        movable = [i for i in infos if i[2] != pb.JOINT_FIXED]
        index = {i[1].decode(): k for k, i in enumerate(movable)}
        missing = [j for j in robot.arm_joints if j not in index]
        if missing:
            raise ModelError(f'arm_joints: {missing} are not movable joints of {self._path.name}')
        self.joint_names = tuple(i[1].decode() for i in movable)
        self._movable = [i[0] for i in movable]
        arm = [index[j] for j in robot.arm_joints]
        self._arm = [self._movable[k] for k in arm]
        self._others = [j for k, j in enumerate(self._movable) if k not in arm]
        self.effort_limits_all = np.array([i[10] for i in movable], float)
        self.velocity_limits = np.array([movable[k][11] for k in arm], float)
        lower = np.array([movable[k][8] for k in arm], float)
        upper = np.array([movable[k][9] for k in arm], float)
        q0 = np.asarray(self.config.initial_arm, float)
        outside = [
            f'{name} {q:.4g} not in [{lo:.4g}, {hi:.4g}]'
            for name, q, lo, hi in zip(robot.arm_joints, q0, lower, upper, strict=True)
            if lo < hi and not lo <= q <= hi  # lower >= upper: a continuous joint
        ]
        if outside:
            raise SimConfigError(f'initial_arm: outside the URDF limits: {"; ".join(outside)}')
        self._arm_effort = self.effort_limits_all[arm]
        self._other_effort = np.delete(self.effort_limits_all, arm)

    def _command(self, q_dot: np.ndarray) -> None:
        c = self._client
        pb.setJointMotorControlArray(
            self.body,
            self._arm,
            pb.VELOCITY_CONTROL,
            targetVelocities=q_dot.tolist(),
            forces=self._arm_effort.tolist(),
            physicsClientId=c,
        )
        if self._others:
            pb.setJointMotorControlArray(
                self.body,
                self._others,
                pb.VELOCITY_CONTROL,
                targetVelocities=[0.0] * len(self._others),
                forces=self._other_effort.tolist(),
                physicsClientId=c,
            )

    def prepare_step(self) -> None:
        """Nothing to prepare: a step needs only its command."""

    def step(self, arm_velocity_command: Sequence[float]) -> WorldState:
        """Advance one control period with the arm velocity command [rad/s, arm_joints order]."""
        cmd = arm_command(arm_velocity_command, len(self._arm))
        self._command(np.clip(cmd, -self.velocity_limits, self.velocity_limits))
        for _ in range(self.physics_steps):
            pb.stepSimulation(physicsClientId=self._client)
        self._step += 1
        return self.state()

    def state(self) -> WorldState:
        """The state of the current control step (base fixed at the origin: see the docstring)."""
        c = self._client
        states = pb.getJointStates(self.body, self._movable, physicsClientId=c)
        zero = np.zeros(3)
        R = np.array(pb.getMatrixFromQuaternion(self._base_orientation)).reshape(3, 3)
        return WorldState(
            step=self._step,
            time=self._step * self.robot.control_period,
            joint_names=self.joint_names,
            positions=np.array([s[0] for s in states]),
            velocities=np.array([s[1] for s in states]),
            efforts=np.array([s[3] for s in states]),
            torso_position=self._base_position.copy(),
            torso_orientation=self._base_orientation.copy(),
            imu_angular_velocity=zero.copy(),
            imu_linear_acceleration=R.T @ np.array([0.0, 0.0, GRAVITY]),
            angular_momentum=zero.copy(),
            fallen=False,
        )

    def __str__(self) -> str:
        return (
            f'fixed-base arm plant (PyBullet): {self.robot.urdf_path}, {self.robot.base_link} -> '
            f'{self.robot.ee_link}, {len(self._arm)} arm joints of {len(self.joint_names)} movable'
        )

    @property
    def client(self) -> int:
        """The PyBullet client id (for tests that read the world directly)."""
        return self._client


def _quaternion_product(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a * b`` of quaternions ``(x, y, z, w)``."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return np.array(
        [
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ]
    )
