"""The robot model the world loads: URDF text with the payload link, and the joint tables.

* :func:`model_urdf_text`: the robot's URDF (``urdf_path``, resolved by
  :func:`fuzzypi_common.paths.resolve_path`), plus, when ``payload_mass > 0``, a solid-sphere link
  ``payload`` fixed to ``ee_link`` (:func:`with_payload`; of :data:`PICKUP_MASS_BEFORE` until it
  is picked up, when ``payload_pickup_time > 0``). Both plants load this same text.
* :func:`joint_tables`: from PyBullet's joint infos of the loaded robot and the config, every
  per-joint array the servos use (:class:`JointTables`), checked against the model: a missing
  joint or link raises :class:`~fuzzypi_sim.errors.ModelError`, a posture outside the limits or a
  joint without gains :class:`~fuzzypi_sim.errors.SimConfigError`.
"""

from __future__ import annotations

import contextlib
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Protocol

import numpy as np
import pybullet as pb
from fuzzypi_common.paths import resolve_path

from fuzzypi_sim.config import GRAVITY, LOWER_BODY, WorldConfig
from fuzzypi_sim.errors import CommandError, ModelError, SimConfigError

PACKAGE = 'fuzzypi_sim'
PICKUP_MASS_BEFORE = 1e-6  # [kg] a payload before it is picked up (1 mg: no effect measured)


class ModelConfig(Protocol):
    """The fields of a plant's config that say which model to load (WorldConfig has them all)."""

    urdf_path: str
    ee_link: str
    payload_mass: float
    payload_offset: tuple[float, float, float]
    payload_radius: float


@lru_cache(maxsize=8)  # every world of a batch loads the same model
def with_payload(
    urdf_text: str, parent: str, mass: float, offset: Sequence[float], radius: float
) -> str:
    """The URDF with a solid-sphere payload link ``payload`` fixed to ``parent`` at ``offset``
    (a hashable sequence, e.g. a tuple)."""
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


def model_urdf_text(config: ModelConfig) -> str:
    """The URDF the world loads: the robot file, plus the payload link when there is one."""
    path = resolve_path(config.urdf_path, PACKAGE)
    try:
        text = path.read_text()
    except OSError as err:
        raise ModelError(f'cannot read URDF {path}: {err}') from err
    if config.payload_mass > 0:
        # A payload picked up mid-run is in the model from the start, as good as massless until
        # the world gives it its mass (PyBullet's changeDynamics). Not 0 kg: a link made massless
        # by changeDynamics leaves the stance visibly off that of the robot without it.
        later = getattr(config, 'payload_pickup_time', 0.0) > 0
        mass = PICKUP_MASS_BEFORE if later else config.payload_mass
        text = with_payload(
            text, config.ee_link, mass, tuple(config.payload_offset), config.payload_radius
        )
    return text


def by_key(table: Mapping, name: str, default=None):
    """``table[name]``, else ``table[name without its l_/r_ prefix]``, else ``default``."""
    if name in table:
        return table[name]
    return table.get(name.split('_', 1)[1], default)


def subtree(infos: Sequence[tuple], link_index: Mapping[str, int], root: str) -> list[int]:
    """Link indices of ``root`` and all its descendants (PyBullet numbers parents first)."""
    members = {link_index[root]}
    for j, info in enumerate(infos):
        if info[16] in members:
            members.add(j)
    return sorted(members)


@dataclass(frozen=True)
class JointTables:
    """Per-joint tables of one loaded robot. Arrays over the movable (revolute) joints are in
    PyBullet's joint order (``joint_names``); ``arm`` and ``hold`` index into them."""

    link_index: dict[str, int]  # link name -> PyBullet link index (base: -1)
    movable: list[int]  # PyBullet joint index of each movable joint
    joint_names: tuple[str, ...]
    lower: np.ndarray  # position limits [rad]
    upper: np.ndarray
    effort_limits: np.ndarray  # [N m]
    velocity_limits_all: np.ndarray  # [rad/s]
    arm: np.ndarray  # positions of the arm joints in the tables, arm_joints order
    hold: np.ndarray  # positions of every other movable joint
    q0: np.ndarray  # initial posture [rad]
    kp: np.ndarray  # holding stiffness [N m/rad], 0 on the arm
    kd: np.ndarray  # holding damping [N m s/rad], 0 on the arm
    kv: np.ndarray  # arm velocity servo P gains [N m s/rad], arm_joints order
    ki: np.ndarray  # arm velocity servo I gains [N m/rad], arm_joints order
    damping: np.ndarray  # kd of the holding joints, kv of the arm joints
    integral_limit: np.ndarray  # anti-windup clamp of the arm integrators [rad]
    velocity_limits: np.ndarray  # of the arm joints, arm_joints order [rad/s]
    friction: list[float]  # Coulomb friction torque of each movable joint [N m]
    upper_body: list[int]  # link indices of the base_link subtree
    implicit: np.ndarray  # movable joints moving upper-body links: implicit damping


def joint_tables(infos: Sequence[tuple], base_name: str, cfg: WorldConfig) -> JointTables:
    """The tables of a robot whose ``pb.getJointInfo`` tuples are ``infos`` and whose base link
    is ``base_name``, for the config ``cfg``."""
    link_index = {info[12].decode(): j for j, info in enumerate(infos)}
    link_index[base_name] = -1
    movable = [j for j, info in enumerate(infos) if info[2] == pb.JOINT_REVOLUTE]
    joint_names = tuple(infos[j][1].decode() for j in movable)
    lower = np.array([infos[j][8] for j in movable])
    upper = np.array([infos[j][9] for j in movable])
    effort_limits = np.array([infos[j][10] for j in movable])
    velocity_limits_all = np.array([infos[j][11] for j in movable])
    col = {name: i for i, name in enumerate(joint_names)}
    for name in (*cfg.arm_joints, *cfg.hold_posture):
        if name not in col:
            raise ModelError(f'joint {name!r} is not a revolute joint of {cfg.urdf_path}')
    for name in (cfg.base_link, cfg.ee_link):
        if name not in link_index:
            raise ModelError(f'link {name!r} is not in {cfg.urdf_path}')
    arm = np.array([col[n] for n in cfg.arm_joints])
    hold = np.array([i for i, n in enumerate(joint_names) if n not in cfg.arm_joints])
    q0 = np.zeros(len(movable))
    for name, q in cfg.hold_posture.items():
        q0[col[name]] = q
    q0[arm] = cfg.initial_arm
    if np.any(q0 < lower) or np.any(q0 > upper):
        bad = [joint_names[i] for i in np.flatnonzero((q0 < lower) | (q0 > upper))]
        raise SimConfigError(f'initial posture outside joint limits at {bad}')
    kp = np.zeros(len(movable))
    kd = np.zeros(len(movable))
    for i in hold:
        name = joint_names[i]
        key = name if name in cfg.hold_gains else name.split('_', 1)[1]
        if key not in cfg.hold_gains:
            raise SimConfigError(f'no hold_gains entry for joint {name!r} (or {key!r})')
        kp[i], kd[i] = cfg.hold_gains[key]
        if name in LOWER_BODY or name.split('_', 1)[1] in LOWER_BODY:
            kp[i] *= cfg.lower_body_stiffness_scale  # realism: a series-elastic body's sway
            kd[i] *= cfg.lower_body_damping_scale
    # Realism, actuator bandwidth: a PI velocity loop on an inertia M has the natural frequency
    # sqrt(ki / M) and the damping kv / (2 sqrt(ki M)); kv * s and ki * s^2 scale the first by s
    # and keep the second.
    s = cfg.arm_bandwidth_scale
    kv = np.array(cfg.arm_kv) * s
    damping = kd.copy()
    damping[arm] = kv
    ki = np.array(cfg.arm_ki) * (s * s)
    effort_limits[arm] *= cfg.arm_torque_scale  # realism: weaker arm actuators
    friction = [by_key(cfg.joint_friction, n, 0.0) for n in joint_names]  # >= 0: WorldConfig
    upper_body = subtree(infos, link_index, cfg.base_link)
    # Implicit damping for the joints moving torso-subtree links (waist, both arms). The legs
    # keep explicit damping: with the feet on the ground their joints move the whole body,
    # whose inertia the joint-space mass matrix (no contacts) does not see.
    implicit = np.array([i for i, j in enumerate(movable) if j in upper_body])
    return JointTables(
        link_index=link_index,
        movable=movable,
        joint_names=joint_names,
        lower=lower,
        upper=upper,
        effort_limits=effort_limits,
        velocity_limits_all=velocity_limits_all,
        arm=arm,
        hold=hold,
        q0=q0,
        kp=kp,
        kd=kd,
        kv=kv,
        ki=ki,
        damping=damping,
        integral_limit=effort_limits[arm] / ki,
        velocity_limits=velocity_limits_all[arm],
        friction=friction,
        upper_body=upper_body,
        implicit=implicit,
    )


def arm_command(values: Sequence[float], n: int) -> np.ndarray:
    """An arm velocity command [rad/s] as a float array of ``n``: a wrong length or a
    non-finite value raises ``CommandError`` (drivers check with ``commands.check_command``
    first; a plant never steps on a bad command)."""
    cmd = np.asarray(values, dtype=float)
    if cmd.shape != (n,):
        raise CommandError(f'arm command must have {n} values, got {cmd.shape}')
    if not np.isfinite(cmd).all():
        raise CommandError(f'arm command must be finite, got {cmd.tolist()}')
    return cmd


class PhysicsClient:
    """A world's own PyBullet client (one per world: worlds never share physics): connected at
    construction, ``reset()`` called at once (a failure disconnects again), closed with the
    world (``close()``, a context manager, or at garbage collection)."""

    def __init__(self) -> None:
        self._client = pb.connect(pb.DIRECT)
        try:
            self.reset()
        except Exception:
            self.close()
            raise

    def reset(self) -> object:  # the subclass builds its world here
        raise NotImplementedError

    def fresh_physics(self, physics_step: float, solver_iterations: int) -> int:
        """Empty the world and set the fixed step and solver (deterministic); the client id."""
        c = self._client
        pb.resetSimulation(physicsClientId=c)
        pb.setGravity(0, 0, -GRAVITY, physicsClientId=c)
        pb.setPhysicsEngineParameter(
            fixedTimeStep=physics_step,
            numSubSteps=0,
            numSolverIterations=solver_iterations,
            deterministicOverlappingPairs=1,
            physicsClientId=c,
        )
        return c

    def set_undamped_links(self, body: int, **dynamics: float) -> None:
        """Every link of ``body``: no artificial damping, never asleep, and the further
        ``changeDynamics`` settings ``dynamics`` (e.g. ``lateralFriction``)."""
        c = self._client
        for link in range(-1, pb.getNumJoints(body, physicsClientId=c)):
            pb.changeDynamics(
                body,
                link,
                linearDamping=0.0,
                angularDamping=0.0,
                activationState=pb.ACTIVATION_STATE_DISABLE_SLEEPING,
                physicsClientId=c,
                **dynamics,
            )

    def close(self) -> None:
        if self._client is not None and self._client >= 0:
            with contextlib.suppress(pb.error):
                pb.disconnect(physicsClientId=self._client)
            self._client = -1

    def __enter__(self):
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:
        with contextlib.suppress(Exception):  # interpreter shutdown
            self.close()
