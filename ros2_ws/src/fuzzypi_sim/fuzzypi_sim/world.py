"""The physical plant: a THOR-RD-like humanoid standing in PyBullet (no ROS in this module).

One class owns one PyBullet world; building it, the servo step and the read-out share that
world's state, which is why they stay together in this one module of over 500 lines.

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
  mass matrix (refreshed every control period; a payload picked up since the first refresh is
  added to it, :meth:`HumanoidWorld.upper_body_inertia`) and ``D`` the diagonal of gains. On
  heavy joints this is the nominal gain; on the light wrists it caps the loop bandwidth near 1/dt
  instead of letting an explicit 1 ms step chatter. The legs keep explicit damping (their feet
  are on the ground, which the mass matrix does not know).

  Commands beyond a joint's velocity limit are clamped; wrong length or non-finite values raise
  :class:`~fuzzypi_sim.errors.CommandError` (drivers check commands with
  :func:`fuzzypi_sim.commands.check_command` first).
* ``state()`` returns the frozen :class:`WorldState` of the current step (measured once per step,
  so its sensor noise is drawn once per step).

Realism (``WorldConfig``, each off by default; the reasons and values in config/sim.yaml), all
here, so that ``sim_node`` and the batch runner, which both step this class, see the same:

* sensors: ``state().positions`` are the encoders' (white noise ``encoder_noise``, then
  quantised to ``encoder_counts`` per revolution; ``true_positions`` are the physical ones), the
  IMU's rate and specific force carry ``gyro_bias`` / ``accel_bias`` and white noise. One seeded
  stream per sensor (``numpy`` Generators spawned from ``noise_seed``), drawn once per step
  whatever the commands: two controllers run with the same seed see the same noise.
* ``transport_delay``: the command given with state k acts during control period k + N (zero
  before), the sensors-to-actuators delay of a real control loop.
* ``arm_bandwidth_scale`` / ``arm_torque_scale``: the arm's velocity loops (kv, ki) and torque
  limits; ``lower_body_stiffness_scale`` / ``lower_body_damping_scale``: the holding servos of the
  ankles, hips and waist (:mod:`fuzzypi_sim.model` applies them).
* ``push_*``: a force on the torso's centre of mass, world direction, over
  [push_start, push_start + push_duration) of sim time.
* ``payload_pickup_time``: the payload (in the model from the start, as good as massless) gets
  its mass and inertia at that sim time; the stance settled without it.

Balance read-out (``state().cop``, ``support_polygon``, ``foot_forces``): the centre of pressure
is the normal-force-weighted mean of every robot-ground contact point (PyBullet's contact
forces), the support polygon the convex hull of the soles (the feet's collision boxes' lower
faces) of the feet that carry more than :data:`fuzzypi_sim.balance.FOOT_CONTACT_FORCE`.

Settle cache (:class:`~fuzzypi_sim.settle_cache.SettleCache`, owned by the caller): the settled
stance of step 0 depends only on ``WorldConfig.settle_key`` and the model's URDF text (hashed); the
first world of a key settles and saves it (``saveBullet``, with the servos' integrators), every
later reset of the same key with the same cache restores it (``restoreState``) instead of simulating
the settle again. The continuation is bit-identical (tested). A world given no cache keeps one of
its own, for its own resets, and removes it on ``close()``; a caller that builds many worlds (the
batch runner, a study's worker) passes one cache to all of them and closes it when done.

Upper-body angular momentum (``upper_body_momentum()``, ``state().angular_momentum``): the torso
subtree about the torso origin, world axes, as :mod:`fuzzypi_sim.momentum` defines it.

The rest lives beside this module: the parameters in :mod:`fuzzypi_sim.config`, the URDF with its
payload and the joint tables in :mod:`fuzzypi_sim.model`, the state in :mod:`fuzzypi_sim.state`;
the engine-independent sensors, balance and momentum (:mod:`fuzzypi_sim.sensors`,
:mod:`fuzzypi_sim.balance`, :mod:`fuzzypi_sim.momentum`), which the MuJoCo plant
(:mod:`fuzzypi_sim.mujoco_world`) shares.

Determinism: fixed time step, sleeping disabled, one PyBullet client per world, one fresh world
per reset; the same config and the same commands give bit-identical states.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from collections.abc import Sequence
from pathlib import Path

import fuzzypi_native
import numpy as np
import pybullet as pb

from fuzzypi_sim.balance import centre_of_pressure, support_polygon
from fuzzypi_sim.bullet import PhysicsClient, joint_infos, link_bodies
from fuzzypi_sim.config import WorldConfig
from fuzzypi_sim.errors import ModelError
from fuzzypi_sim.model import (
    PICKUP_MASS_BEFORE,
    DelayedCommand,
    joint_tables,
    model_urdf_text,
    sphere_inertia,
)
from fuzzypi_sim.model import block_of as _block
from fuzzypi_sim.momentum import body_joint_inertia, momentum_about
from fuzzypi_sim.sensors import encoder_reading, has_fallen, imu_reading, noise_streams
from fuzzypi_sim.servo import joint_servos
from fuzzypi_sim.settle_cache import SettleCache
from fuzzypi_sim.state import WorldState

__all__ = ['HumanoidWorld', 'WorldConfig', 'WorldState', 'noise_streams']


class HumanoidWorld(PhysicsClient):
    """The simulated humanoid; see the module docstring for the API and the physics."""

    def __init__(self, config: WorldConfig, settle_cache: SettleCache | None = None) -> None:
        self.config = config
        self._urdf_file: str | None = None
        self._own_cache = settle_cache is None
        self._settle_cache = SettleCache() if settle_cache is None else settle_cache
        super().__init__()

    # ---- construction -------------------------------------------------------------------------
    def reset(self) -> WorldState:
        """Rebuild a fresh world in the initial stance; return the state of step 0."""
        cfg = self.config
        c = self.fresh_physics(cfg.physics_step, cfg.solver_iterations)
        plane = pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=c)
        self._ground = pb.createMultiBody(0, plane, physicsClientId=c)
        pb.changeDynamics(self._ground, -1, lateralFriction=cfg.friction, physicsClientId=c)
        self._load_robot()
        self._noise = noise_streams(cfg.noise_seed)
        self._step = 0
        self._command = DelayedCommand(self.velocity_limits, cfg.transport_delay)
        settled = self._settle_cache.get(self._settle_key)
        if settled is None:
            self._settle()
        else:
            pb.restoreState(fileName=settled.physics, physicsClientId=c)
            self._servo.integral = settled.integral
            self._tau = settled.tau.copy()
            self._read_joints()
        self._v_prev = tuple(self._torso_kinematics()[2].tolist())
        self._state = self._measure()
        return self._state

    def _settle(self) -> None:
        """Let the servos hold the initial posture for ``settle_time``, then cache the stance."""
        cfg = self.config
        self._servo.integral = np.zeros(len(self._arm))
        self._tau = np.zeros(len(self._movable))
        self._place_on_ground()
        self._read_joints()
        zero = np.zeros(len(self._arm))
        for i in range(round(cfg.settle_time / cfg.physics_step)):
            if i % cfg.physics_steps == 0:
                self._update_damping()
            self._physics_step(zero)
        path = self._settle_cache.new_file('.bullet')
        pb.saveBullet(path, physicsClientId=self._client)
        self._settle_cache.put(self._settle_key, path, self._servo.integral, self._tau)

    def _load_robot(self) -> None:
        cfg, c = self.config, self._client
        text = model_urdf_text(cfg)
        self._settle_key = (cfg.settle_key, hashlib.sha256(text.encode()).hexdigest())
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
        base_name = pb.getBodyInfo(self.body, physicsClientId=c)[0].decode()
        infos = joint_infos(self.body, c)
        self.joints = t = joint_tables(infos, base_name, cfg)
        self.link_index = t.link_index
        self.joint_names = t.joint_names
        self.lower, self.upper = t.lower, t.upper
        self.effort_limits = t.effort_limits
        self.velocity_limits_all = t.velocity_limits_all
        self.velocity_limits = t.velocity_limits
        self._movable, self._arm, self._q0 = t.movable, t.arm, t.q0
        self._upper_body, self._implicit = t.upper_body, t.implicit
        self.set_undamped_links(self.body, lateralFriction=cfg.friction)  # feet and ground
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
        self._servo = joint_servos(t, cfg.physics_step)
        self._mass_block = _block(self._implicit + 6)  # the floating base's 6 DoF come first
        dyn = [pb.getDynamicsInfo(self.body, j, physicsClientId=c) for j in self._upper_body]
        self._ub_mass = np.array([d[0] for d in dyn])
        self._ub_inertia = np.array([d[2] for d in dyn])
        self.torso_index = self.link_index[cfg.base_link]
        self.ee_index = self.link_index[cfg.ee_link]
        self._feet = []
        for name in cfg.foot_links:
            if name not in self.link_index:
                raise ModelError(f'foot_links: link {name!r} is not in {cfg.urdf_path}')
            self._feet.append(self.link_index[name])
        self._soles = np.array([self._sole_corners(f) for f in self._feet]).reshape(-1, 4, 3)
        self._foot_of = {link: i for i, link in enumerate(self._feet)}
        self._sole_list = [[tuple(c) for c in sole.tolist()] for sole in self._soles]
        self._readout = [*self._upper_body, *self._feet]  # one getLinkStates per step
        self._ub_torso = self._upper_body.index(self.torso_index)
        self._ub_ee = self._upper_body.index(self.ee_index)
        self._push = (0, 0)
        if cfg.push_force > 0 and cfg.push_duration > 0:
            first = round(cfg.push_start / cfg.physics_step)
            self._push = (first, first + round(cfg.push_duration / cfg.physics_step))
            d = np.array(cfg.push_direction)
            self._push_force = (cfg.push_force * d / np.linalg.norm(d)).tolist()
        self._pickup, self._picked_up = -1, False
        if cfg.payload_pickup_time > 0:
            self._pickup = round(cfg.payload_pickup_time / cfg.physics_step)
            self._payload = self.link_index['payload']
            carrying = set()  # the payload's ancestors: the joints that carry it
            link = infos[self._payload].parent
            while link != -1:
                carrying.add(link)
                link = infos[link].parent
            implicit = [self._movable[i] for i in self._implicit]
            rows = [i for i, joint in enumerate(implicit) if joint in carrying]
            self._carriers = [implicit[i] for i in rows]
            self._carrier_axes = [
                np.array(pb.getJointInfo(self.body, j, physicsClientId=c)[13])
                for j in self._carriers
            ]
            self._carriers_block = np.ix_(rows, rows)
            added = cfg.payload_mass - PICKUP_MASS_BEFORE  # the tree keeps the load-time mass
            self._pickup_increment = (added, sphere_inertia(added, cfg.payload_radius))

    def _sole_corners(self, foot: int) -> np.ndarray:
        """The 4 corners of a foot's sole (its collision box's lowest face) in its CoM frame."""
        shapes = pb.getCollisionShapeData(self.body, foot, physicsClientId=self._client)
        boxes = [sh for sh in shapes if sh[2] == pb.GEOM_BOX]
        if not boxes:
            raise ModelError(f'foot_links: link {foot} has no collision box for a sole')
        half = np.array(boxes[0][3]) / 2.0
        pos, orn = boxes[0][5], boxes[0][6]
        r = np.array(pb.getMatrixFromQuaternion(orn)).reshape(3, 3)
        corners = [(sx * half[0], sy * half[1], -half[2]) for sx in (-1, 1) for sy in (-1, 1)]
        return np.array([np.array(pos) + r @ np.array(c) for c in corners])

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
    def _read_joints(self) -> None:
        """Read every movable joint's position and velocity: after each physics step (the
        state the next one starts from, and the one a control step measures) and after the
        world is placed or restored. Nothing else moves the joints between two reads."""
        states = pb.getJointStates(self.body, self._movable, physicsClientId=self._client)
        n = len(self._movable)
        self._q, self._qd = np.empty(n), np.empty(n)  # each [s[0] for s in states], [s[1] ...]
        fuzzypi_native.joint_state_columns(states, self._q, self._qd)
        self._damping_ready = False

    def prepare_step(self) -> None:
        """Compute what the next :meth:`step` needs before its command is known (the damping at
        this posture); :meth:`step` does it if nobody did. A lockstep driver calls it while it
        waits for the command, so the command's answer does not wait for it."""
        if not self._damping_ready:
            self._update_damping()
            self._damping_ready = True

    def _update_damping(self) -> None:
        """The servos' implicit upper-body damping at this posture (:mod:`fuzzypi_sim.servo`)."""
        self._servo.set_mass_block(self.upper_body_inertia())

    def upper_body_inertia(self) -> np.ndarray:
        """``M_u``: the implicit joints' block of the joint-space mass matrix at the joints'
        last read positions [kg m^2], the payload's mass included once it is picked up."""
        m = pb.calculateMassMatrix(self.body, self._q.tolist(), physicsClientId=self._client)
        rows, cols = self._mass_block
        n = len(self._implicit)
        if isinstance(rows, slice):  # only the block becomes an array: m[rows][cols] in rows
            m_u = np.empty((n, n))
            fuzzypi_native.square_block(m, rows.start, m_u)
        else:
            m_u = np.ascontiguousarray(np.array(m)[rows, cols])
        if self._picked_up:
            m_u[self._carriers_block] += self._picked_up_inertia()
        return m_u

    def _picked_up_inertia(self) -> np.ndarray:
        """What the picked-up payload adds to the inertia of the implicit joints that carry it.
        calculateMassMatrix keeps the masses of the inverse-dynamics tree PyBullet builds at its
        first call, so it never sees ``changeDynamics``: without this the servos' damping would
        act as if the payload were still as good as massless."""
        c = self._client
        frames = pb.getLinkStates(
            self.body, [self._payload, *self._carriers], computeForwardKinematics=1,
            physicsClientId=c,
        )  # fmt: skip
        rot = [np.array(pb.getMatrixFromQuaternion(s[5])).reshape(3, 3) for s in frames[1:]]
        axes = np.array([r @ a for r, a in zip(rot, self._carrier_axes, strict=True)])
        points = np.array([s[4] for s in frames[1:]])
        mass, inertia = self._pickup_increment
        return body_joint_inertia(mass, inertia * np.eye(3), frames[0][0], axes, points)

    def _physics_step(self, q_dot_cmd: np.ndarray) -> None:
        """One physics step under the servos' torques (module docstring) at the joints' last
        read state; the joints are read again after it."""
        tau = np.empty(len(self._movable))
        self._servo.torque(self._q, self._qd, q_dot_cmd, tau)
        pb.setJointMotorControlArray(
            self.body,
            self._movable,
            pb.TORQUE_CONTROL,
            forces=tau.tolist(),
            physicsClientId=self._client,
        )
        pb.stepSimulation(physicsClientId=self._client)
        self._tau = tau
        self._read_joints()

    def step(self, arm_velocity_command: Sequence[float] | np.ndarray) -> WorldState:
        """Advance one control period with the arm velocity command [rad/s, arm_joints order]."""
        cmd = self._command(arm_velocity_command)  # clamped, transport_delay periods late
        self._v_prev = self._v
        self.prepare_step()
        n = self.config.physics_steps
        for i in range(self._step * n, (self._step + 1) * n):
            if self._push[0] <= i < self._push[1]:
                com = pb.getLinkState(self.body, self.torso_index, physicsClientId=self._client)[0]
                pb.applyExternalForce(
                    self.body,
                    self.torso_index,
                    self._push_force,
                    com,
                    pb.WORLD_FRAME,
                    physicsClientId=self._client,
                )
            if i == self._pickup:
                self._pick_up()
            self._physics_step(cmd)
        self._step += 1
        self._state = self._measure()
        return self._state

    def _pick_up(self) -> None:
        """The payload gets its mass and inertia (a solid sphere, as in the model)."""
        cfg = self.config
        inertia = sphere_inertia(cfg.payload_mass, cfg.payload_radius)
        pb.changeDynamics(
            self.body,
            self._payload,
            mass=cfg.payload_mass,
            localInertiaDiagonal=[inertia] * 3,
            physicsClientId=self._client,
        )
        i = self._upper_body.index(self._payload)
        self._ub_mass[i] = cfg.payload_mass
        self._ub_inertia[i] = inertia
        self._picked_up = True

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

    def state(self) -> WorldState:
        """The state of the current control step."""
        return self._state

    def _measure(self) -> WorldState:
        """Read the physics out once per step; the sensors' realism acts here."""
        cfg, c = self.config, self._client
        q = self._q
        links = pb.getLinkStates(
            self.body,
            self._readout,
            computeLinkVelocity=1,
            computeForwardKinematics=1,
            physicsClientId=c,
        )
        n_ub = len(self._upper_body)
        ub = links[:n_ub]
        # the links' s[0], getMatrixFromQuaternion(s[1]), s[6] and s[7] as (n_ub, .) arrays
        com, rot, v, w_links = (
            np.empty((n_ub, 3)),
            np.empty((n_ub, 3, 3)),
            np.empty((n_ub, 3)),
            np.empty((n_ub, 3)),
        )
        fuzzypi_native.link_state_columns(links, com, rot, v, w_links)
        t = ub[self._ub_torso]
        origin, quat, w = np.array(t[4]), np.array(t[5]), np.array(t[7])
        # the torso origin's velocity v_com + w x (origin - com), in plain floats: one vector
        (vx, vy, vz), (wx, wy, wz), (ox, oy, oz), (cx, cy, cz) = t[6], t[7], t[4], t[0]
        dx, dy, dz = ox - cx, oy - cy, oz - cz
        self._v = (vx + (wy * dz - wz * dy), vy + (wz * dx - wx * dz), vz + (wx * dy - wy * dx))
        momentum = fuzzypi_native.momentum_about(  # momentum.momentum_about's twin
            origin, self._ub_mass, self._ub_inertia, com, rot, v, w_links
        )
        matrix = pb.getMatrixFromQuaternion(t[5])
        r = np.array(matrix).reshape(3, 3)
        gyro, acc = imu_reading(r, w, self._v, self._v_prev, cfg, self._noise)
        measured = encoder_reading(q, cfg, self._noise)
        cop, polygon, forces = self._balance(links[n_ub:])
        return WorldState(
            step=self._step,
            time=self._step * cfg.control_period,
            joint_names=self.joint_names,
            positions=measured,
            velocities=self._qd,
            efforts=self._tau.copy(),
            torso_position=origin,
            torso_orientation=quat,
            imu_angular_velocity=gyro,
            imu_linear_acceleration=acc,
            angular_momentum=momentum,
            fallen=has_fallen(oz, matrix[8], cfg),  # matrix[8] = r[2, 2]
            true_positions=q,
            ee_position=np.array(ub[self._ub_ee][4]),
            cop=cop,
            support_polygon=polygon,
            foot_forces=forces,
            torso_velocity=np.array(self._v),
            torso_angular_velocity=w,
        )

    def _balance(self, feet: Sequence[tuple]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Centre of pressure, support polygon and per-foot normal force (module docstring);
        ``feet``: the feet's link states. Plain floats: a handful of points per step."""
        contacts = pb.getContactPoints(
            bodyA=self.body, bodyB=self._ground, physicsClientId=self._client
        )
        cop, forces = centre_of_pressure(
            ((p[9], p[6], p[3]) for p in contacts), self._foot_of, len(self._feet)
        )
        poses = ((s[0], pb.getMatrixFromQuaternion(s[1])) for s in feet)
        return cop, support_polygon(poses, self._sole_list, forces), np.array(forces)

    def upper_body_momentum(self) -> np.ndarray:
        """Upper-body angular momentum about the torso origin, world axes [N m s]."""
        com, rot, v, w = link_bodies(self.body, self._upper_body, self._client)
        origin = self._torso_kinematics()[0]
        return momentum_about(origin, self._ub_mass, self._ub_inertia, com, rot, v, w)

    @property
    def client(self) -> int:
        """The PyBullet client id (for tests and tools that read the world directly)."""
        return self._client

    @property
    def upper_body_links(self) -> list[int]:
        return list(self._upper_body)

    def __str__(self) -> str:
        c = self.config
        return (
            f'PyBullet world: {c.urdf_path}, physics_step {c.physics_step} s x {c.physics_steps}, '
            f'payload {c.payload_mass} kg at {list(c.payload_offset)} m in {c.ee_link}'
        )

    def close(self) -> None:
        super().close()
        if self._urdf_file is not None:
            Path(self._urdf_file).unlink(missing_ok=True)
            self._urdf_file = None
        cache = getattr(self, '_settle_cache', None)  # None: construction failed before it
        if cache is not None and self._own_cache:
            cache.close()
