"""The same humanoid on MuJoCo: a second plant behind :class:`~fuzzypi_sim.state.Plant` (no ROS).

:class:`MujocoWorld` takes the same :class:`~fuzzypi_sim.config.WorldConfig` and returns the same
:class:`~fuzzypi_sim.state.WorldState` as :class:`~fuzzypi_sim.world.HumanoidWorld` (PyBullet),
so ``sim_node`` and the batch runner step either (``engine: mujoco``,
:func:`fuzzypi_sim.plants.humanoid_world`). What is the same on both engines comes from the same
modules: the URDF with its payload and the joint tables (:mod:`fuzzypi_sim.model`), the momentum
definition (:mod:`fuzzypi_sim.momentum`), the sensors' realism (:mod:`fuzzypi_sim.sensors`), the
centre of pressure and support polygon (:mod:`fuzzypi_sim.balance`).

The model is built at run time from the URDF text the PyBullet plant loads, with ``MjSpec``: the
URDF's ``<mujoco>`` compiler element keeps every link a body of its own (``fusestatic`` false:
else the jointless pelvis is welded to the world) and drops the visuals; the pelvis gets a free
joint, the world a floor plane. Self-collision is off, as PyBullet's default: the robot's geoms
collide with the floor only (``contype`` 1, ``conaffinity`` 0; the floor the other way round).
Contact and solver settings are ``WorldConfig.mujoco`` (config/sim.yaml's ``mujoco`` section);
sliding friction is ``friction`` on both sides of a contact.

The servos are HumanoidWorld's, step by step (see its module docstring): every physics step reads
the joints and applies, as generalised forces (``qfrc_applied``), the arm's PI velocity loops with
their clamped integrators and every other joint's PD hold, each clamped to its effort limit; the
waist's and arms' damping is discretised implicitly with the upper-body block of MuJoCo's
joint-space inertia, refreshed once per control period. Gearbox friction (``joint_friction``) is
MuJoCo's ``frictionloss`` (a constraint that resists motion up to that torque, as PyBullet's
velocity motor of force = the friction). Commands beyond a joint's URDF velocity limit are clamped
(MuJoCo keeps no velocity limits), torques beyond its effort limit too. MuJoCo's joint limits and
friction loss are soft constraints where PyBullet's are hard; the difference is what the parity
table (``engine_parity``) measures.

Read-out, once per control step after ``mj_forward`` (what ``mj_step`` leaves describes the state
before its last integration): joint positions and velocities, the torso frame's pose and twist,
the upper body's links for the momentum, the contacts' normal forces (``mj_contactForce``) for the
centre of pressure. Realism as on PyBullet: sensor noise and bias, transport delay, the arm's
bandwidth and torque and the lower body's compliance (scaled gains), pushes (``xfrc_applied`` on
the torso's centre of mass), the payload picked up (``body_mass``, ``body_inertia``, then
``mj_setConst``).

Compiled: the physics steps of a control period and the read-out run in
``fuzzypi_native.MujocoPlant`` (MuJoCo's C functions on the same ``MjModel`` and ``MjData``, the
same servo object), the twin of this module's Python loop, which ``compiled=False`` runs and the
tests hold it to, bit for bit; the settle too.

Settle cache: the settled stance is ``mj_getState(mjSTATE_INTEGRATION)`` with the servos'
integrators, in the same :class:`~fuzzypi_sim.settle_cache.SettleCache` under a key that names
the engine; restored with ``mj_setState``. Determinism: a fresh model and data per reset, a fixed
step, one thread; the same config and commands give bit-identical states.
"""

from __future__ import annotations

import hashlib
import xml.etree.ElementTree as ET
from collections.abc import Sequence

import fuzzypi_native
import mujoco
import numpy as np

from fuzzypi_sim.balance import FOOT_CONTACT_FORCE, centre_of_pressure, support_polygon
from fuzzypi_sim.config import GRAVITY, WorldConfig
from fuzzypi_sim.errors import ModelError
from fuzzypi_sim.model import (
    DelayedCommand,
    block_of,
    index_of,
    joint_tables,
    model_urdf_text,
    sphere_inertia,
    urdf_joint_infos,
)
from fuzzypi_sim.momentum import cross
from fuzzypi_sim.sensors import encoder_reading, has_fallen, imu_reading, noise_streams
from fuzzypi_sim.servo import joint_servos
from fuzzypi_sim.settle_cache import SettleCache
from fuzzypi_sim.state import WorldState

__all__ = ['MujocoWorld', 'mujoco_spec']

START_HEIGHT = 1.5  # [m] the pelvis before the robot is lowered onto the floor
STATE = mujoco.mjtState.mjSTATE_INTEGRATION  # everything mj_step's result depends on


def mujoco_spec(cfg: WorldConfig, urdf_text: str) -> mujoco.MjSpec:
    """The world of ``cfg`` as an ``MjSpec``: the robot of ``urdf_text`` on a free joint above a
    floor plane, with the contact and solver options of ``cfg.mujoco``."""
    root = ET.fromstring(urdf_text)
    for old in root.findall('mujoco'):
        root.remove(old)
    extension = ET.Element('mujoco')
    ET.SubElement(extension, 'compiler', discardvisual='true', fusestatic='false')
    root.insert(0, extension)
    try:
        spec = mujoco.MjSpec.from_string(ET.tostring(root, encoding='unicode'))
    except ValueError as exc:
        raise ModelError(f'MuJoCo cannot read {cfg.urdf_path}: {exc}') from exc
    o = cfg.mujoco
    opt = spec.option
    opt.timestep = cfg.physics_step
    opt.gravity = [0.0, 0.0, -GRAVITY]
    opt.integrator = getattr(mujoco.mjtIntegrator, f'mjINT_{o.integrator.upper()}')
    opt.cone = getattr(mujoco.mjtCone, f'mjCONE_{o.cone.upper()}')
    opt.impratio = o.impratio
    opt.iterations = o.iterations
    opt.tolerance = o.tolerance
    friction = [cfg.friction, 0.005, 0.0001]  # sliding; MuJoCo's torsional and rolling defaults
    for geom in spec.geoms:
        geom.contype, geom.conaffinity = 1, 0
        geom.condim = o.condim
        geom.friction = friction
        geom.solref = list(o.contact_solref)
        geom.solimp = list(o.contact_solimp)
    base = spec.worldbody.first_body()
    if base is None:
        raise ModelError(f'{cfg.urdf_path} has no link MuJoCo can make a body of')
    base.add_freejoint()
    base.pos = [0.0, 0.0, START_HEIGHT]
    spec.worldbody.add_geom(
        name='floor',
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[0.0, 0.0, 1.0],
        contype=0,
        conaffinity=1,
        condim=o.condim,
        friction=friction,
        solref=list(o.contact_solref),
        solimp=list(o.contact_solimp),
    )
    return spec


class MujocoWorld:
    """The simulated humanoid on MuJoCo; see the module docstring."""

    def __init__(
        self, config: WorldConfig, settle_cache: SettleCache | None = None, compiled: bool = True
    ) -> None:
        self.config = config
        self.compiled = compiled
        self._own_cache = settle_cache is None
        self._settle_cache = SettleCache() if settle_cache is None else settle_cache
        self._text = model_urdf_text(config)
        self._settle_key = (
            config.settle_key,
            hashlib.sha256(self._text.encode()).hexdigest(),
        )
        self.reset()

    # ---- construction -------------------------------------------------------------------------
    def reset(self) -> WorldState:
        """Rebuild a fresh world in the initial stance; return the state of step 0."""
        cfg = self.config
        self._build()
        self._noise = noise_streams(cfg.noise_seed)
        self._step = 0
        self._command = DelayedCommand(self.velocity_limits, cfg.transport_delay)
        settled = self._settle_cache.get(self._settle_key)
        if settled is None:
            self._settle()
        else:
            mujoco.mj_setState(self.model, self.data, settled.physics, STATE)
            self._servo.integral = settled.integral
            self._tau = settled.tau.copy()
            self._read_joints()
        mujoco.mj_forward(self.model, self.data)
        self._v_prev = self._torso_twist()[0]
        self._state = self._measure()
        return self._state

    def _build(self) -> None:
        """Compile the model and make its data; the tables the servos and the read-out use."""
        cfg = self.config
        spec = mujoco_spec(cfg, self._text)
        try:
            m = spec.compile()
        except ValueError as exc:
            raise ModelError(f'MuJoCo cannot compile {cfg.urdf_path}: {exc}') from exc
        names = [m.body(b).name for b in range(m.nbody)]
        base_name = names[1]
        t_joints = urdf_joint_infos(self._text, names[2:], base_name)
        self.joints = t = joint_tables(t_joints, base_name, cfg)
        self.joint_names = t.joint_names
        self.lower, self.upper = t.lower, t.upper
        self.effort_limits = t.effort_limits
        self.velocity_limits_all = t.velocity_limits_all
        self.velocity_limits = t.velocity_limits
        self._arm, self._q0 = t.arm, t.q0
        self.body_of = {name: b for b, name in enumerate(names)}  # link name -> body id
        joints = [m.joint(name) for name in t.joint_names]
        qpos = np.array([int(j.qposadr[0]) for j in joints])
        self._qpos = index_of(qpos)
        dofs = np.array([int(j.dofadr[0]) for j in joints])
        self._dof = index_of(dofs)
        for dof, torque in zip(dofs, t.friction, strict=True):
            m.dof_frictionloss[dof] = torque
            m.dof_solref[dof] = cfg.mujoco.friction_solref
        self._servo = joint_servos(t, cfg.physics_step)
        self._n_movable = len(t.movable)
        self._mass_block = block_of(dofs[t.implicit])
        self._mass = np.zeros((m.nv, m.nv))
        link_names = {j: name for name, j in t.link_index.items()}
        self._upper_body = np.array([self.body_of[link_names[j]] for j in t.upper_body])
        self.torso_body = self.body_of[cfg.base_link]
        self.ee_body = self.body_of[cfg.ee_link]
        self._root = int(m.body_rootid[self.torso_body])
        self._ub_torso = int(np.flatnonzero(self._upper_body == self.torso_body)[0])
        self._feet = []
        for name in cfg.foot_links:
            if name not in self.body_of:
                raise ModelError(f'foot_links: link {name!r} is not in {cfg.urdf_path}')
            self._feet.append(self.body_of[name])
        self._foot_of = {b: i for i, b in enumerate(self._feet)}
        self._soles = [self._sole_corners(m, f) for f in self._feet]
        self._floor = m.geom('floor').id
        self._geom_body = m.geom_bodyid.tolist()
        self._push = (-1, -1)
        if cfg.push_force > 0 and cfg.push_duration > 0:
            first = round(cfg.push_start / cfg.physics_step)
            self._push = (first, first + round(cfg.push_duration / cfg.physics_step))
            d = np.array(cfg.push_direction)
            self._push_force = cfg.push_force * d / np.linalg.norm(d)
        self._pickup = -1
        if cfg.payload_pickup_time > 0:
            self._pickup = round(cfg.payload_pickup_time / cfg.physics_step)
            self._payload = self.body_of['payload']
        self.model = m
        self.data = mujoco.MjData(m)
        self._contact_force = np.zeros(6)
        self._core = None
        if self.compiled:
            self._core = fuzzypi_native.MujocoPlant(
                m,
                self.data,
                self._servo,
                qpos=qpos.tolist(),
                dof=dofs.tolist(),
                mass_block=dofs[t.implicit].tolist(),
                torso=self.torso_body,
                ee=self.ee_body,
                root=self._root,
                upper_body=self._upper_body.tolist(),
                feet=self._feet,
                soles=[x for sole in self._soles for corner in sole for x in corner],
                floor=self._floor,
                foot_contact_force=FOOT_CONTACT_FORCE,
            )
            if self._push[0] >= 0:
                self._core.set_push(*self._push, self._push_force)

    @staticmethod
    def _sole_corners(m: mujoco.MjModel, body: int) -> list[tuple[float, float, float]]:
        """The 4 corners of a foot's sole (its collision box's lowest face) in its body frame."""
        boxes = [
            g
            for g in range(m.ngeom)
            if m.geom_bodyid[g] == body and m.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX
        ]
        if not boxes:
            raise ModelError(f'foot_links: body {m.body(body).name!r} has no collision box')
        g = boxes[0]
        half = m.geom_size[g]
        flat = np.zeros(9)
        mujoco.mju_quat2Mat(flat, m.geom_quat[g])
        r = flat.reshape(3, 3)
        corners = [(sx * half[0], sy * half[1], -half[2]) for sx in (-1, 1) for sy in (-1, 1)]
        out = []
        for c in corners:
            x, y, z = (m.geom_pos[g] + r @ np.array(c)).tolist()
            out.append((x, y, z))
        return out

    def _settle(self) -> None:
        """Let the servos hold the initial posture for ``settle_time``, then cache the stance."""
        cfg = self.config
        self._servo.integral = np.zeros(len(self._arm))
        self._tau = np.zeros(self._n_movable)
        self._place_on_ground()
        self._read_joints()
        steps = round(cfg.settle_time / cfg.physics_step)
        if self._core is not None:
            self._core.settle(steps, cfg.physics_steps, self._q, self._qd, self._tau)
        else:
            zero = np.zeros(len(self._arm))
            for i in range(steps):
                if i % cfg.physics_steps == 0:
                    mujoco.mj_forward(self.model, self.data)  # the inertia at this posture
                    self._update_damping()
                self._physics_step(zero)
        state = np.empty(mujoco.mj_stateSize(self.model, STATE))
        mujoco.mj_getState(self.model, self.data, state, STATE)
        self._settle_cache.put(self._settle_key, state, self._servo.integral, self._tau)

    def _place_on_ground(self) -> None:
        """Set the initial posture and lower the upright robot until its lowest point touches."""
        m, d = self.model, self.data
        d.qpos[self._qpos] = self._q0
        d.qpos[:7] = [0.0, 0.0, START_HEIGHT, 1.0, 0.0, 0.0, 0.0]
        mujoco.mj_kinematics(m, d)
        lowest = np.inf
        for g in range(m.ngeom):
            if g == self._floor:
                continue
            r = d.geom_xmat[g].reshape(3, 3)
            centre, half = m.geom_aabb[g, :3], m.geom_aabb[g, 3:]
            low = d.geom_xpos[g, 2] + r[2] @ centre - np.abs(r[2]) @ half
            lowest = min(lowest, float(low))
        d.qpos[2] = START_HEIGHT - lowest + 0.001

    # ---- stepping -----------------------------------------------------------------------------
    def _read_joints(self) -> None:
        """Read every movable joint's position and velocity (after each physics step, and after
        the world is placed or restored)."""
        self._q = self.data.qpos[self._qpos].copy()
        self._qd = self.data.qvel[self._dof].copy()
        self._damping_ready = False

    def prepare_step(self) -> None:
        """Compute what the next :meth:`step` needs before its command is known (the damping at
        this posture, from the inertia the read-out's ``mj_forward`` left); :meth:`step` does it
        if nobody did."""
        if not self._damping_ready:
            if self._core is None:
                self._update_damping()
            else:
                self._core.update_damping()
            self._damping_ready = True

    def _update_damping(self) -> None:
        """The servos' implicit upper-body damping at this posture (:mod:`fuzzypi_sim.servo`)."""
        mujoco.mj_fullM(self.model, self.data, self._mass)
        self._servo.set_mass_block(np.ascontiguousarray(self._mass[self._mass_block]))

    def _physics_step(self, q_dot_cmd: np.ndarray) -> None:
        """One physics step under the servos' torques at the joints' last read state."""
        tau = np.empty(self._n_movable)
        self._servo.torque(self._q, self._qd, q_dot_cmd, tau)
        self.data.qfrc_applied[self._dof] = tau
        mujoco.mj_step(self.model, self.data)
        self._tau = tau
        self._read_joints()

    def step(self, arm_velocity_command: Sequence[float] | np.ndarray) -> WorldState:
        """Advance one control period with the arm velocity command [rad/s, arm_joints order]."""
        cmd = self._command(arm_velocity_command)  # clamped, transport_delay periods late
        self._v_prev = self._v
        self.prepare_step()
        n = self.config.physics_steps
        first, last = self._step * n, (self._step + 1) * n
        if self._core is None:
            push = self.data.xfrc_applied[self.torso_body]
            for i in range(first, last):
                if i == self._push[0]:
                    push[:3] = self._push_force
                elif i == self._push[1]:
                    push[:3] = 0.0
                if i == self._pickup:
                    self._pick_up()
                self._physics_step(cmd)
        else:
            self._compiled_steps(cmd, first, last)
        self._step += 1
        self._state = self._measure()
        return self._state

    def _compiled_steps(self, cmd: np.ndarray, first: int, last: int) -> None:
        """Physics steps ``first`` to ``last - 1`` in the compiled loop; the payload is picked up
        between two of them (the push is the loop's own)."""
        core, n = self._core, self._n_movable
        q, qd, tau = np.empty(n), np.empty(n), np.empty(n)
        if first <= self._pickup < last:
            core.physics_steps(cmd, first, self._pickup, q, qd, tau)
            self._pick_up()
            first = self._pickup
        core.physics_steps(cmd, first, last, q, qd, tau)
        self._q, self._qd, self._tau = q, qd, tau
        self._damping_ready = False

    def _pick_up(self) -> None:
        """The payload gets its mass and inertia (a solid sphere, as in the model)."""
        cfg, m = self.config, self.model
        m.body_mass[self._payload] = cfg.payload_mass
        m.body_inertia[self._payload] = sphere_inertia(cfg.payload_mass, cfg.payload_radius)
        # mj_setConst works on the data at the model's reference posture: keep the state apart
        state = np.empty(mujoco.mj_stateSize(m, STATE))
        mujoco.mj_getState(m, self.data, state, STATE)
        mujoco.mj_setConst(m, self.data)
        mujoco.mj_setState(m, self.data, state, STATE)

    # ---- read-out (after mj_forward) ----------------------------------------------------------
    def _torso_twist(self) -> tuple[tuple[float, float, float], np.ndarray]:
        """The torso frame origin's velocity (plain floats) and its angular velocity, world."""
        d = self.data
        b = self.torso_body
        # the velocity of the point subtree_com[root] moving with the body, moved to its origin
        wx, wy, wz, vx, vy, vz = d.cvel[b].tolist()
        ox, oy, oz = d.xpos[b].tolist()
        cx, cy, cz = d.subtree_com[self._root].tolist()
        dx, dy, dz = ox - cx, oy - cy, oz - cz
        v = (vx + (wy * dz - wz * dy), vy + (wz * dx - wx * dz), vz + (wx * dy - wy * dx))
        return v, np.array((wx, wy, wz))

    def state(self) -> WorldState:
        """The state of the current control step."""
        return self._state

    def _measure(self) -> WorldState:
        """Read the physics out once per step; the sensors' realism acts here."""
        cfg, q = self.config, self._q
        read_out = self._read_out if self._core is None else self._core.forward_read_out
        v, w, origin, quat, r, momentum, ee, cop, forces, polygon = read_out()
        self._v = v
        gyro, acc = imu_reading(r, w, v, self._v_prev, cfg, self._noise)
        return WorldState(
            step=self._step,
            time=self._step * cfg.control_period,
            joint_names=self.joint_names,
            positions=encoder_reading(q, cfg, self._noise),
            velocities=self._qd,
            efforts=self._tau.copy(),
            torso_position=origin,
            torso_orientation=quat,
            imu_angular_velocity=gyro,
            imu_linear_acceleration=acc,
            angular_momentum=momentum,
            fallen=has_fallen(float(origin[2]), float(r[2, 2]), cfg),
            true_positions=q,
            ee_position=ee,
            cop=cop,
            support_polygon=polygon,
            foot_forces=forces,
            torso_velocity=np.array(v),
            torso_angular_velocity=w,
        )

    def _read_out(self) -> tuple:
        """mj_forward, then the engine's part of :meth:`_measure` (the Python twin of
        ``MujocoPlant.forward_read_out``): (torso origin velocity as 3 floats, angular velocity,
        origin, quaternion xyzw, rotation, momentum, end effector, CoP, foot forces, polygon)."""
        m, d = self.model, self.data
        mujoco.mj_forward(m, d)
        v, w = self._torso_twist()
        ub = self._upper_body
        com = d.xipos[ub]
        cvel = d.cvel[ub]
        w_links = cvel[:, :3]
        v_links = cvel[:, 3:] + cross(w_links, com - d.subtree_com[self._root])
        rot = d.ximat[ub].reshape(-1, 3, 3)
        b = self.torso_body
        origin = d.xpos[b].copy()
        momentum = fuzzypi_native.momentum_about(  # momentum.momentum_about's twin
            origin,
            m.body_mass[ub],
            m.body_inertia[ub],
            com,
            rot,
            v_links,
            np.ascontiguousarray(w_links),
        )
        wxyz = d.xquat[b]
        quat = np.array([wxyz[1], wxyz[2], wxyz[3], wxyz[0]])
        r = d.xmat[b].reshape(3, 3).copy()
        cop, forces = centre_of_pressure(self._contacts(), self._foot_of, len(self._feet))
        poses = ((d.xpos[f].tolist(), d.xmat[f].tolist()) for f in self._feet)
        polygon = support_polygon(poses, self._soles, forces)
        ee = d.xpos[self.ee_body].copy()
        return v, w, origin, quat, r, momentum, ee, cop, np.array(forces), polygon

    def _contacts(self) -> list[tuple[float, list[float], int]]:
        """(normal force [N], world point, robot body id) of every robot-floor contact."""
        m, d = self.model, self.data
        out: list[tuple[float, list[float], int]] = []
        n = d.ncon
        if n == 0:
            return out
        contacts = d.contact
        geoms = contacts.geom[:n].tolist()
        points = contacts.pos[:n].tolist()
        active = (contacts.efc_address[:n] >= 0).tolist()
        f6 = self._contact_force
        floor, body_of = self._floor, self._geom_body
        for i in range(n):
            g1, g2 = geoms[i]
            if not active[i] or (g1 != floor and g2 != floor):
                continue
            mujoco.mj_contactForce(m, d, i, f6)
            out.append((float(f6[0]), points[i], body_of[g2 if g1 == floor else g1]))
        return out

    def upper_body_momentum(self) -> np.ndarray:
        """Upper-body angular momentum about the torso origin, world axes [N m s]."""
        return self._state.angular_momentum.copy()

    @property
    def upper_body_bodies(self) -> list[int]:
        """MuJoCo body ids of the upper body (the torso's subtree)."""
        return [int(b) for b in self._upper_body]

    def __str__(self) -> str:
        c = self.config
        return (
            f'MuJoCo {mujoco.__version__} world: {c.urdf_path}, physics_step {c.physics_step} s x '
            f'{c.physics_steps}, payload {c.payload_mass} kg at {list(c.payload_offset)} m in '
            f'{c.ee_link}'
        )

    def close(self) -> None:
        cache = getattr(self, '_settle_cache', None)  # None: construction failed before it
        if cache is not None and self._own_cache:
            cache.close()

    def __enter__(self) -> MujocoWorld:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
