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

Upper-body angular momentum (what ``/torso/angular_momentum`` carries). The upper body is the
subtree of the model rooted at the ``torso`` link: torso, head, both arms with their tool flanges,
and the payload. Its angular momentum about the torso link frame's origin ``o`` (a point moving
with the torso), in world-aligned axes, with absolute (world) velocities::

    L = sum_i [ R_i I_i R_i^T omega_i + m_i (c_i - o) x v_i ]     [N m s]

with, for link ``i``: mass ``m_i``, principal inertia ``I_i`` about its centre of mass in its
inertial frame of world orientation ``R_i``, world position ``c_i`` and world velocity ``v_i`` of
its centre of mass and world angular velocity ``omega_i``. This is the paper's "angular momentum at
the torso" whose Y (pitch) component feeds the Fuzzy-PI law (eq. 15, e_h,y).

Determinism: fixed time step, sleeping disabled, one PyBullet client per world, one fresh world
per reset; the same config and the same commands give bit-identical states.
"""

from __future__ import annotations

import contextlib
import math
import os
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pybullet as pb

from fuzzypi_sim.errors import CommandError, ModelError, SimConfigError

GRAVITY = 9.81
ARM_JOINTS = (
    'r_shoulder_pitch',
    'r_shoulder_roll',
    'r_shoulder_yaw',
    'r_elbow_pitch',
    'r_wrist_yaw',
    'r_wrist_roll',
    'r_wrist_pitch',
)

# Initial posture of the joints that hold still (name -> rad). The legs are slightly bent
# (hip -0.15, knee 0.3, ankle -0.15 keeps the pelvis above the ankles); the left arm hangs.
DEFAULT_HOLD_POSTURE = {
    'waist_yaw': 0.0,
    'l_shoulder_pitch': 0.1,
    'l_shoulder_roll': 0.15,
    'l_shoulder_yaw': 0.0,
    'l_elbow_pitch': -0.3,
    'l_wrist_yaw': 0.0,
    'l_wrist_roll': 0.0,
    'l_wrist_pitch': 0.0,
    'l_hip_yaw': 0.0,
    'l_hip_roll': 0.0,
    'l_hip_pitch': -0.15,
    'l_knee_pitch': 0.3,
    'l_ankle_pitch': -0.15,
    'l_ankle_roll': 0.0,
    'r_hip_yaw': 0.0,
    'r_hip_roll': 0.0,
    'r_hip_pitch': -0.15,
    'r_knee_pitch': 0.3,
    'r_ankle_pitch': -0.15,
    'r_ankle_roll': 0.0,
}

# Coulomb friction of the gearboxes [N m], by joint name without its l_/r_ prefix. It is what
# damps the slow whole-body sway on the ankles: their explicit kd must stay small, since a foot
# that lifts has almost no inertia beyond the joint.
DEFAULT_JOINT_FRICTION = {'ankle_pitch': 2.0, 'ankle_roll': 2.0}

# PD gains (kp N m/rad, kd N m s/rad) of the holding servos, by joint name without its l_/r_
# prefix. Legs: stiff enough to stand with margin over gravity's toppling stiffness m g h
# (about 650 N m/rad at the ankles) yet soft enough that the torso leans by a degree or two when
# the arm reaches with 5 kg. Damping is kept low on joints with little inertia beyond them
# (ankles, wrists), where explicit torque damping at a 1 ms step would go unstable.
DEFAULT_HOLD_GAINS = {
    'waist_yaw': (800.0, 20.0),
    'hip_yaw': (1000.0, 10.0),
    'hip_roll': (3000.0, 100.0),
    'hip_pitch': (2000.0, 100.0),
    'knee_pitch': (3000.0, 100.0),
    'ankle_pitch': (1500.0, 8.0),
    'ankle_roll': (2500.0, 8.0),
    'shoulder_pitch': (300.0, 5.0),
    'shoulder_roll': (300.0, 5.0),
    'shoulder_yaw': (100.0, 1.0),
    'elbow_pitch': (150.0, 2.0),
    'wrist_yaw': (20.0, 0.1),
    'wrist_roll': (20.0, 0.1),
    'wrist_pitch': (20.0, 0.1),
}


def _tuple(values: Sequence[float], n: int, name: str) -> tuple[float, ...]:
    out = tuple(float(v) for v in values)
    if len(out) != n or not all(math.isfinite(v) for v in out):
        raise SimConfigError(f'{name} must be {n} finite numbers, got {values!r}')
    return out


# WorldConfig fields as ROS parameters (see WorldConfig.from_parameters).
PARAMETER_SCALARS = (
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
PARAMETER_VECTORS = ('initial_arm', 'arm_kv', 'arm_ki', 'payload_offset')
PARAMETER_MAPS = ('hold_gains', 'joint_friction', 'hold_posture')  # one parameter per key


def _map_value(value: object) -> object:
    return tuple(float(v) for v in value) if isinstance(value, (list, tuple)) else float(value)


@dataclass(frozen=True)
class WorldConfig:
    """Every parameter of the simulated world. Units SI; angles rad."""

    urdf_path: str = 'urdf/thor_rd.urdf'
    physics_step: float = 0.001
    control_period: float = 0.004
    arm_joints: tuple[str, ...] = ARM_JOINTS
    base_link: str = 'torso'
    ee_link: str = 'r_tool_flange'
    # Elbow bent, hand in front of and below the shoulder, far from limits and singularities;
    # a 0.25 m reach with a 0.3 m lift stays inside the workspace (see config/sim.yaml).
    initial_arm: tuple[float, ...] = (0.2, -0.1, 0.0, -1.5, 0.0, 0.0, -0.3)
    hold_posture: Mapping[str, float] = field(default_factory=lambda: dict(DEFAULT_HOLD_POSTURE))
    # Arm velocity servos, per arm joint: proportional [N m s/rad] and integral [N m/rad] gains.
    # for ~40 rad/s and damping ~0.7 with the 5 kg tool (stiffer and better damped without).
    arm_kv: tuple[float, ...] = (130.0, 75.0, 60.0, 60.0, 1.0, 8.0, 8.0)
    arm_ki: tuple[float, ...] = (4000.0, 2200.0, 1700.0, 1800.0, 30.0, 240.0, 240.0)
    hold_gains: Mapping[str, tuple[float, float]] = field(
        default_factory=lambda: dict(DEFAULT_HOLD_GAINS)
    )
    joint_friction: Mapping[str, float] = field(
        default_factory=lambda: dict(DEFAULT_JOINT_FRICTION)
    )
    payload_mass: float = 0.0
    payload_offset: tuple[float, float, float] = (0.0, 0.0, -0.05)  # in the ee_link frame [m]
    payload_radius: float = 0.05  # solid sphere [m]
    friction: float = 1.0
    solver_iterations: int = 50
    settle_time: float = 4.0  # sim time the servos hold before step 0 [s]
    gyro_noise: float = 0.0  # std of white noise added to the IMU angular velocity [rad/s]
    accel_noise: float = 0.0  # std of white noise added to the IMU acceleration [m/s^2]
    noise_seed: int = 0
    fall_tilt: float = 0.6  # torso tilt from upright that counts as fallen [rad]
    fall_height: float = 0.6  # torso origin height below which the robot has fallen [m]

    def __post_init__(self) -> None:
        if not (self.physics_step > 0 and math.isfinite(self.physics_step)):
            raise SimConfigError(f'physics_step must be > 0, got {self.physics_step}')
        ratio = self.control_period / self.physics_step
        if self.control_period <= 0 or abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise SimConfigError(
                f'control_period {self.control_period} must be a positive whole multiple of '
                f'physics_step {self.physics_step}'
            )
        n = len(self.arm_joints)
        object.__setattr__(self, 'arm_joints', tuple(self.arm_joints))
        object.__setattr__(self, 'initial_arm', _tuple(self.initial_arm, n, 'initial_arm'))
        object.__setattr__(self, 'arm_kv', _tuple(self.arm_kv, n, 'arm_kv'))
        object.__setattr__(self, 'arm_ki', _tuple(self.arm_ki, n, 'arm_ki'))
        object.__setattr__(self, 'payload_offset', _tuple(self.payload_offset, 3, 'payload_offset'))
        if min(self.arm_kv) < 0 or min(self.arm_ki) <= 0:
            raise SimConfigError('arm_kv must be >= 0 and arm_ki > 0')
        if not (self.payload_mass >= 0 and math.isfinite(self.payload_mass)):
            raise SimConfigError(f'payload_mass must be >= 0 kg, got {self.payload_mass}')
        if self.payload_radius <= 0:
            raise SimConfigError(f'payload_radius must be > 0, got {self.payload_radius}')
        if self.settle_time < 0 or self.gyro_noise < 0 or self.accel_noise < 0:
            raise SimConfigError('settle_time, gyro_noise and accel_noise must be >= 0')

    @property
    def physics_steps(self) -> int:
        """Physics steps per control period."""
        return round(self.control_period / self.physics_step)

    @classmethod
    def from_parameters(cls, params: Mapping[str, object]) -> WorldConfig:
        """Config from flat ROS parameters (config/robot.yaml + config/sim.yaml, maps as dotted
        names such as ``hold_gains.knee_pitch``); a missing one keeps its default, other keys
        are ignored. ``sim_node`` and the in-process batch runner both build the world this way.
        """
        defaults = cls()
        values: dict[str, object] = {}
        for name in PARAMETER_SCALARS:
            if name in params:
                values[name] = type(getattr(defaults, name))(params[name])
        for name in PARAMETER_VECTORS:
            if name in params:
                values[name] = tuple(params[name])
        if 'arm_joints' in params:
            values['arm_joints'] = tuple(params['arm_joints'])
        for name in ('base_link', 'control_period'):
            if name in params:
                values[name] = type(getattr(defaults, name))(params[name])
        for name in PARAMETER_MAPS:
            values[name] = {
                key: _map_value(params.get(f'{name}.{key}', default))
                for key, default in getattr(defaults, name).items()
            }
        return cls(**values)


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

    @property
    def torso_pitch(self) -> float:
        """Forward lean of the torso [rad]: angle of its z axis towards world +x."""
        r = np.array(pb.getMatrixFromQuaternion(self.torso_orientation)).reshape(3, 3)
        return math.atan2(r[0, 2], r[2, 2])

    def position_of(self, names: Sequence[str]) -> np.ndarray:
        index = {n: i for i, n in enumerate(self.joint_names)}
        return self.positions[[index[n] for n in names]]


def resolve_path(path: str | os.PathLike) -> Path:
    """A relative path is taken against $FUZZYPI_ROOT if set, else the working directory."""
    p = Path(path)
    if not p.is_absolute():
        p = Path(os.environ.get('FUZZYPI_ROOT', '.')) / p
    return p


def with_payload(
    urdf_text: str, parent: str, mass: float, offset: Sequence[float], radius: float
) -> str:
    """The URDF with a solid-sphere payload link ``payload`` fixed to ``parent`` at ``offset``."""
    root = ET.fromstring(urdf_text)
    if not any(link.get('name') == parent for link in root.iter('link')):
        raise ModelError(f'payload parent link {parent!r} is not in the URDF')
    inertia = 2.0 * mass * radius * radius / 5.0
    xyz = ' '.join(f'{v:.9g}' for v in offset)
    link = ET.SubElement(root, 'link', name='payload')
    inertial = ET.SubElement(link, 'inertial')
    ET.SubElement(inertial, 'origin', xyz='0 0 0', rpy='0 0 0')
    ET.SubElement(inertial, 'mass', value=f'{mass:.9g}')
    ET.SubElement(
        inertial,
        'inertia',
        ixx=f'{inertia:.9g}',
        iyy=f'{inertia:.9g}',
        izz=f'{inertia:.9g}',
        ixy='0',
        ixz='0',
        iyz='0',
    )
    for tag in ('visual', 'collision'):
        el = ET.SubElement(link, tag)
        ET.SubElement(ET.SubElement(el, 'geometry'), 'sphere', radius=f'{radius:.9g}')
    joint = ET.SubElement(root, 'joint', name='payload_joint', type='fixed')
    ET.SubElement(joint, 'parent', link=parent)
    ET.SubElement(joint, 'child', link='payload')
    ET.SubElement(joint, 'origin', xyz=xyz, rpy='0 0 0')
    return ET.tostring(root, encoding='unicode')


def model_urdf_text(config: WorldConfig) -> str:
    """The URDF the world loads: the robot file, plus the payload link when there is one."""
    path = resolve_path(config.urdf_path)
    try:
        text = path.read_text()
    except OSError as err:
        raise ModelError(f'cannot read URDF {path}: {err}') from err
    if config.payload_mass > 0:
        text = with_payload(
            text, config.ee_link, config.payload_mass, config.payload_offset, config.payload_radius
        )
    return text


def momentum_about(
    point: np.ndarray,
    mass: np.ndarray,
    inertia: np.ndarray,
    com: np.ndarray,
    rot: np.ndarray,
    v: np.ndarray,
    w: np.ndarray,
) -> np.ndarray:
    """Angular momentum of rigid bodies about ``point`` in world axes (see module docstring).

    Shapes: mass (n,), inertia (n, 3) principal moments, com/v/w (n, 3) world, rot (n, 3, 3)
    world orientation of each inertial frame.
    """
    spin = np.einsum('nij,nj,nkj,nk->ni', rot, inertia, rot, w)
    orbit = np.cross(com - point, mass[:, None] * v)
    return (spin + orbit).sum(axis=0)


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
        self.link_index = {info[12].decode(): j for j, info in enumerate(infos)}
        self.link_index[pb.getBodyInfo(self.body, physicsClientId=c)[0].decode()] = -1
        movable = [j for j, info in enumerate(infos) if info[2] == pb.JOINT_REVOLUTE]
        self._movable = movable
        self.joint_names = tuple(infos[j][1].decode() for j in movable)
        self.lower = np.array([infos[j][8] for j in movable])
        self.upper = np.array([infos[j][9] for j in movable])
        self.effort_limits = np.array([infos[j][10] for j in movable])
        self.velocity_limits_all = np.array([infos[j][11] for j in movable])
        col = {name: i for i, name in enumerate(self.joint_names)}
        for name in (*cfg.arm_joints, *cfg.hold_posture):
            if name not in col:
                raise ModelError(f'joint {name!r} is not a revolute joint of {cfg.urdf_path}')
        for name in (cfg.base_link, cfg.ee_link):
            if name not in self.link_index:
                raise ModelError(f'link {name!r} is not in {cfg.urdf_path}')
        self._arm = np.array([col[n] for n in cfg.arm_joints])
        self._hold = np.array(
            [i for i, n in enumerate(self.joint_names) if n not in cfg.arm_joints]
        )
        self._q0 = np.zeros(len(movable))
        for name, q in cfg.hold_posture.items():
            self._q0[col[name]] = q
        self._q0[self._arm] = cfg.initial_arm
        if np.any(self._q0 < self.lower) or np.any(self._q0 > self.upper):
            bad = [
                self.joint_names[i]
                for i in np.flatnonzero((self._q0 < self.lower) | (self._q0 > self.upper))
            ]
            raise SimConfigError(f'initial posture outside joint limits at {bad}')
        self._kp = np.zeros(len(movable))
        self._kd = np.zeros(len(movable))
        for i in self._hold:
            name = self.joint_names[i]
            key = name if name in cfg.hold_gains else name.split('_', 1)[1]
            if key not in cfg.hold_gains:
                raise SimConfigError(f'no hold_gains entry for joint {name!r} (or {key!r})')
            self._kp[i], self._kd[i] = cfg.hold_gains[key]
        self._kv = np.array(cfg.arm_kv)
        self._damping = self._kd.copy()  # kd of the holding joints, kv of the arm joints
        self._damping[self._arm] = self._kv
        self._ki = np.array(cfg.arm_ki)
        self._integral_limit = self.effort_limits[self._arm] / self._ki
        self.velocity_limits = self.velocity_limits_all[self._arm]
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
        friction = [self._by_key(cfg.joint_friction, n, 0.0) for n in self.joint_names]
        if min(friction) < 0:
            raise SimConfigError(f'joint_friction must be >= 0 N m, got {cfg.joint_friction}')
        pb.setJointMotorControlArray(
            self.body,
            movable,
            pb.VELOCITY_CONTROL,
            targetVelocities=[0.0] * len(movable),
            forces=friction,
            physicsClientId=c,
        )
        self._upper_body = self._subtree(infos, cfg.base_link)
        # Implicit damping for the joints moving torso-subtree links (waist, both arms). The legs
        # keep explicit damping: with the feet on the ground their joints move the whole body,
        # whose inertia the joint-space mass matrix (no contacts) does not see.
        self._implicit = np.array([i for i, j in enumerate(movable) if j in self._upper_body])
        self._damping_eff = np.diag(self._damping)
        dyn = [pb.getDynamicsInfo(self.body, j, physicsClientId=c) for j in self._upper_body]
        self._ub_mass = np.array([d[0] for d in dyn])
        self._ub_inertia = np.array([d[2] for d in dyn])
        self.torso_index = self.link_index[cfg.base_link]
        self.ee_index = self.link_index[cfg.ee_link]

    @staticmethod
    def _by_key(table: Mapping, name: str, default=None):
        """``table[name]``, else ``table[name without its l_/r_ prefix]``, else ``default``."""
        if name in table:
            return table[name]
        return table.get(name.split('_', 1)[1], default)

    def _subtree(self, infos: list, root: str) -> list[int]:
        """Link indices of ``root`` and all its descendants (PyBullet numbers parents first)."""
        start = self.link_index[root]
        members = {start}
        for j, info in enumerate(infos):
            if info[16] in members:
                members.add(j)
        return sorted(members)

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
        states = pb.getLinkStates(
            self.body,
            self._upper_body,
            computeLinkVelocity=1,
            computeForwardKinematics=1,
            physicsClientId=self._client,
        )
        com = np.array([s[0] for s in states])
        rot = np.array([pb.getMatrixFromQuaternion(s[1]) for s in states]).reshape(-1, 3, 3)
        v = np.array([s[6] for s in states])
        w = np.array([s[7] for s in states])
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
