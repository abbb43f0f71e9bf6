"""The physical plant: a THOR-RD-like humanoid standing in PyBullet (no ROS in this module).

API (what ``sim_node`` and the in-process batch runner both drive)::

    from fuzzypi_sim.world import HumanoidWorld, WorldConfig
    with HumanoidWorld(WorldConfig(urdf_path='urdf/thor_rd.urdf', payload_mass=5.0)) as world:
        s = world.state()              # step 0, sim time 0.0, after the settle phase
        for k in range(2500):          # 10 s at control_period 0.004
            s = world.step(q_dot)      # one control period; q_dot [rad/s] in arm_joints order
        world.reset()                  # a fresh world (new PyBullet world, same config)

* ``WorldConfig`` (frozen) holds every parameter; ``HumanoidWorld(config)`` builds the world and
  calls :meth:`HumanoidWorld.reset`.
* ``reset()`` empties the PyBullet world, loads a ground plane and the robot (plus the payload,
  when ``payload_mass > 0``, as an extra link fixed to the tool flange), sets the initial posture,
  puts the feet on the ground, then lets the servos settle for ``settle_time`` seconds with zero arm
  command. Sim time then restarts at 0 (step 0).
* ``step(q_dot)`` advances one ``control_period`` = ``physics_steps`` fixed physics steps. Every
  physics step re-reads the joint states and re-applies all joint torques:

  - arm joints: a velocity servo, PI on the velocity error with a clamped integrator (anti-windup)
    and the joint's effort limit: ``tau = kv e + ki * integral(e)``, ``e = q_dot_cmd - q_dot``.
    With a zero command the integral is minus the position drift, so the arm holds against gravity
    with a small sag, as a real velocity servo does.
  - every other joint (waist, legs, left arm): a PD servo to its initial posture with finite
    stiffness, ``tau = kp (q0 - q) - kd q_dot``, effort-limited. The torso therefore leans when the
    arm reaches or carries a load. Nothing else holds the robot up: if it falls, it falls
    (``state().fallen``).
  - gearbox friction (``joint_friction``, the ankles by default): PyBullet's velocity motor with
    target 0 and max force = the friction torque, an implicit constraint that resists motion up
    to that torque. It damps the slow whole-body sway that the ankles' small kd cannot.

  The damping terms of the waist and both arms (``kv``, ``kd``) are discretised implicitly
  (backward Euler), as a discrete-time servo designed for its plant is: they act as
  ``D_eff = D (M_u + dt D)^-1 M_u``, with ``M_u`` the upper-body block of PyBullet's joint-space
  mass matrix (refreshed every control period) and ``D`` the diagonal of gains. On heavy joints
  this is the nominal gain; on the light wrists it caps the loop bandwidth near 1/dt instead of
  letting an explicit 1 ms step chatter. The legs keep explicit damping (their feet are on the
  ground, which the mass matrix does not know).

  Commands beyond a joint's velocity limit are clamped; wrong length or non-finite values raise
  :class:`~fuzzypi_sim.errors.CommandError` (drivers check commands with
  :func:`fuzzypi_sim.commands.check_command` first).
* ``state()`` returns a frozen :class:`WorldState` of the current step.

Upper-body angular momentum (``upper_body_momentum()``, ``state().angular_momentum``): the torso
subtree about the torso origin, world axes, as :mod:`fuzzypi_sim.momentum` defines it.

The rest lives beside this module: the parameters in :mod:`fuzzypi_sim.config`, the URDF with its
payload and the joint tables in :mod:`fuzzypi_sim.model`, the state in :mod:`fuzzypi_sim.state`.

Determinism: fixed time step, sleeping disabled, one PyBullet client per world, one fresh world
per reset; the same config and the same commands give bit-identical states.
"""

from __future__ import annotations

import contextlib
import math
import os
import tempfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pybullet as pb

from fuzzypi_sim.config import GRAVITY, WorldConfig
from fuzzypi_sim.errors import CommandError
from fuzzypi_sim.model import joint_tables, model_urdf_text
from fuzzypi_sim.momentum import link_bodies, momentum_about
from fuzzypi_sim.state import WorldState

__all__ = ['HumanoidWorld', 'WorldConfig', 'WorldState']


class HumanoidWorld:
    """The simulated humanoid; see the module docstring for the API and the physics."""

    def __init__(self, config: WorldConfig) -> None:
        self.config = config
        self._client = pb.connect(pb.DIRECT)
        self._urdf_file: str | None = None
        try:
            self.reset()
        except Exception:
            self.close()
            raise

    # ---- construction -------------------------------------------------------------------------
    def reset(self) -> WorldState:
        """Rebuild a fresh world in the initial stance; return the state of step 0."""
        cfg, c = self.config, self._client
        pb.resetSimulation(physicsClientId=c)
        pb.setGravity(0, 0, -GRAVITY, physicsClientId=c)
        pb.setPhysicsEngineParameter(
            fixedTimeStep=cfg.physics_step,
            numSubSteps=0,
            numSolverIterations=cfg.solver_iterations,
            deterministicOverlappingPairs=1,
            physicsClientId=c,
        )
        plane = pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=c)
        self._ground = pb.createMultiBody(0, plane, physicsClientId=c)
        pb.changeDynamics(self._ground, -1, lateralFriction=cfg.friction, physicsClientId=c)
        self._load_robot()
        self._rng = np.random.default_rng(cfg.noise_seed)
        self._step = 0
        self._integral = np.zeros(len(self._arm))
        self._tau = np.zeros(len(self._movable))
        self._place_on_ground()
        zero = np.zeros(len(self._arm))
        for i in range(round(cfg.settle_time / cfg.physics_step)):
            if i % cfg.physics_steps == 0:
                self._update_damping()
            self._physics_step(zero)
        self._update_damping()
        self._v_prev = self._torso_kinematics()[2]
        return self.state()

    def _load_robot(self) -> None:
        cfg, c = self.config, self._client
        text = model_urdf_text(cfg)
        if self._urdf_file is None:
            fd, self._urdf_file = tempfile.mkstemp(prefix='fuzzypi_sim_', suffix='.urdf')
            os.close(fd)
        Path(self._urdf_file).write_text(text)
        self.body = pb.loadURDF(
            self._urdf_file,
            [0, 0, 1.5],
            useFixedBase=False,
            flags=pb.URDF_USE_INERTIA_FROM_FILE,
            physicsClientId=c,
        )
        n = pb.getNumJoints(self.body, physicsClientId=c)
        infos = [pb.getJointInfo(self.body, j, physicsClientId=c) for j in range(n)]
        base_name = pb.getBodyInfo(self.body, physicsClientId=c)[0].decode()
        self.joints = t = joint_tables(infos, base_name, cfg)
        self.link_index = t.link_index
        self.joint_names = t.joint_names
        self.lower, self.upper = t.lower, t.upper
        self.effort_limits = t.effort_limits
        self.velocity_limits_all = t.velocity_limits_all
        self.velocity_limits = t.velocity_limits
        self._movable, self._arm, self._q0 = t.movable, t.arm, t.q0
        self._kp, self._ki = t.kp, t.ki
        self._damping = t.damping
        self._integral_limit = t.integral_limit
        self._upper_body, self._implicit = t.upper_body, t.implicit
        # Every link: no artificial damping, no sleeping; feet and ground get friction.
        for link in range(-1, n):
            pb.changeDynamics(
                self.body,
                link,
                linearDamping=0.0,
                angularDamping=0.0,
                activationState=pb.ACTIVATION_STATE_DISABLE_SLEEPING,
                lateralFriction=cfg.friction,
                physicsClientId=c,
            )
        # PyBullet's velocity motors, target 0: with max force = the joint's friction they are
        # its Coulomb friction (an implicit constraint, resisting motion up to that torque); on
        # every other joint force 0 disables them. All actuation is the torques we apply.
        pb.setJointMotorControlArray(
            self.body,
            self._movable,
            pb.VELOCITY_CONTROL,
            targetVelocities=[0.0] * len(self._movable),
            forces=t.friction,
            physicsClientId=c,
        )
        self._damping_eff = np.diag(self._damping)
        dyn = [pb.getDynamicsInfo(self.body, j, physicsClientId=c) for j in self._upper_body]
        self._ub_mass = np.array([d[0] for d in dyn])
        self._ub_inertia = np.array([d[2] for d in dyn])
        self.torso_index = self.link_index[cfg.base_link]
        self.ee_index = self.link_index[cfg.ee_link]

    def _place_on_ground(self) -> None:
        """Set the initial posture and lower the upright robot until its lowest point touches."""
        c = self._client
        for j, q in zip(self._movable, self._q0, strict=True):
            pb.resetJointState(self.body, j, q, 0.0, physicsClientId=c)
        pb.resetBasePositionAndOrientation(self.body, [0, 0, 1.5], [0, 0, 0, 1], physicsClientId=c)
        lowest = min(
            pb.getAABB(self.body, j, physicsClientId=c)[0][2]
            for j in range(-1, pb.getNumJoints(self.body, physicsClientId=c))
        )
        pb.resetBasePositionAndOrientation(
            self.body, [0, 0, 1.5 - lowest + 0.001], [0, 0, 0, 1], physicsClientId=c
        )

    # ---- stepping -----------------------------------------------------------------------------
    def _update_damping(self) -> None:
        """Implicitly discretised upper-body damping D (M_u + dt D)^-1 M_u at this posture."""
        c = self._client
        q = [s[0] for s in pb.getJointStates(self.body, self._movable, physicsClientId=c)]
        m = np.array(pb.calculateMassMatrix(self.body, q, physicsClientId=c))
        u = self._implicit
        m_u = m[np.ix_(u + 6, u + 6)]  # the floating base's 6 DoF come first
        d = np.diag(self._damping[u])
        self._damping_eff[np.ix_(u, u)] = d @ np.linalg.solve(
            m_u + self.config.physics_step * d, m_u
        )

    def _physics_step(self, q_dot_cmd: np.ndarray) -> None:
        c = self._client
        states = pb.getJointStates(self.body, self._movable, physicsClientId=c)
        q = np.fromiter((s[0] for s in states), float, len(states))
        qd = np.fromiter((s[1] for s in states), float, len(states))
        arm = self._arm
        target = np.zeros(len(qd))
        target[arm] = q_dot_cmd
        err = q_dot_cmd - qd[arm]
        tau = self._kp * (self._q0 - q) + self._damping_eff @ (target - qd)
        self._integral = np.clip(
            self._integral + err * self.config.physics_step,
            -self._integral_limit,
            self._integral_limit,
        )
        tau[arm] += self._ki * self._integral
        tau = np.clip(tau, -self.effort_limits, self.effort_limits)
        pb.setJointMotorControlArray(
            self.body, self._movable, pb.TORQUE_CONTROL, forces=tau.tolist(), physicsClientId=c
        )
        pb.stepSimulation(physicsClientId=c)
        self._tau = tau

    def step(self, arm_velocity_command: Sequence[float]) -> WorldState:
        """Advance one control period with the arm velocity command [rad/s, arm_joints order]."""
        cmd = np.asarray(arm_velocity_command, dtype=float)
        if cmd.shape != (len(self._arm),):
            raise CommandError(f'arm command must have {len(self._arm)} values, got {cmd.shape}')
        if not np.all(np.isfinite(cmd)):
            raise CommandError(f'arm command must be finite, got {cmd.tolist()}')
        cmd = np.clip(cmd, -self.velocity_limits, self.velocity_limits)
        self._v_prev = self._torso_kinematics()[2]
        self._update_damping()
        for _ in range(self.config.physics_steps):
            self._physics_step(cmd)
        self._step += 1
        return self.state()

    # ---- read-out -----------------------------------------------------------------------------
    def _torso_kinematics(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Torso frame origin position, orientation (xyzw), origin velocity, angular velocity."""
        s = pb.getLinkState(
            self.body,
            self.torso_index,
            computeLinkVelocity=1,
            computeForwardKinematics=1,
            physicsClientId=self._client,
        )
        com, origin = np.array(s[0]), np.array(s[4])
        w = np.array(s[7])
        v_origin = np.array(s[6]) + np.cross(w, origin - com)
        return origin, np.array(s[5]), v_origin, w

    def upper_body_momentum(self) -> np.ndarray:
        """Upper-body angular momentum about the torso origin, world axes [N m s]."""
        com, rot, v, w = link_bodies(self.body, self._upper_body, self._client)
        origin = self._torso_kinematics()[0]
        return momentum_about(origin, self._ub_mass, self._ub_inertia, com, rot, v, w)

    def state(self) -> WorldState:
        """The state of the current control step."""
        cfg, c = self.config, self._client
        states = pb.getJointStates(self.body, self._movable, physicsClientId=c)
        origin, quat, v, w = self._torso_kinematics()
        r = np.array(pb.getMatrixFromQuaternion(quat)).reshape(3, 3)
        accel = (v - self._v_prev) / cfg.control_period + np.array([0.0, 0.0, GRAVITY])
        gyro = r.T @ w
        acc = r.T @ accel
        if cfg.gyro_noise > 0:
            gyro = gyro + self._rng.normal(0.0, cfg.gyro_noise, 3)
        if cfg.accel_noise > 0:
            acc = acc + self._rng.normal(0.0, cfg.accel_noise, 3)
        tilt = math.acos(max(-1.0, min(1.0, r[2, 2])))
        return WorldState(
            step=self._step,
            time=self._step * cfg.control_period,
            joint_names=self.joint_names,
            positions=np.array([s[0] for s in states]),
            velocities=np.array([s[1] for s in states]),
            efforts=self._tau.copy(),
            torso_position=origin,
            torso_orientation=quat,
            imu_angular_velocity=gyro,
            imu_linear_acceleration=acc,
            angular_momentum=self.upper_body_momentum(),
            fallen=bool(origin[2] < cfg.fall_height or tilt > cfg.fall_tilt),
        )

    @property
    def client(self) -> int:
        """The PyBullet client id (for tests and tools that read the world directly)."""
        return self._client

    @property
    def upper_body_links(self) -> list[int]:
        return list(self._upper_body)

    def close(self) -> None:
        if self._client is not None and self._client >= 0:
            with contextlib.suppress(pb.error):
                pb.disconnect(physicsClientId=self._client)
            self._client = -1
        if self._urdf_file is not None:
            Path(self._urdf_file).unlink(missing_ok=True)
            self._urdf_file = None

    def __enter__(self) -> HumanoidWorld:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:
        with contextlib.suppress(Exception):  # interpreter shutdown
            self.close()
