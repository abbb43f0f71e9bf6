"""The robot model the world loads: URDF text with the payload link, and the joint tables.

* :func:`model_urdf_text`: the robot's URDF (``urdf_path``, resolved by
  :func:`fuzzypi_common.paths.resolve_path`), plus, when ``payload_mass > 0``, a solid-sphere link
  ``payload`` fixed to ``ee_link`` (:func:`with_payload`; of :data:`PICKUP_MASS_BEFORE` until it
  is picked up, when ``payload_pickup_time > 0``). Both plants load this same text.
* :func:`joint_tables`: from the loaded robot's joints (:class:`JointInfo`, engine-neutral: each
  plant reads them from its engine or, :func:`urdf_joint_infos`, from the URDF) and the
  config, every per-joint array the servos use (:class:`JointTables`), checked against the model:
  a missing joint or link raises :class:`~fuzzypi_sim.errors.ModelError`, a posture outside the
  limits or a joint without gains :class:`~fuzzypi_sim.errors.SimConfigError`.

No physics engine in this module: the PyBullet and MuJoCo plants both build on it.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections import deque
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Protocol

import numpy as np
from fuzzypi_common.paths import resolve_path

from fuzzypi_sim.config import LOWER_BODY, WorldConfig
from fuzzypi_sim.errors import CommandError, ModelError, SimConfigError

PACKAGE = 'fuzzypi_sim'
PICKUP_MASS_BEFORE = 1e-6  # [kg] a payload before it is picked up (1 mg: no effect measured)


def sphere_inertia(mass: float, radius: float) -> float:
    """The principal moment of inertia of a solid sphere, the payload's shape [kg m^2]."""
    return 2.0 * mass * radius**2 / 5.0


class ModelConfig(Protocol):
    """The fields of a plant's config that say which model to load (WorldConfig has them all)."""

    @property
    def urdf_path(self) -> str: ...
    @property
    def ee_link(self) -> str: ...
    @property
    def payload_mass(self) -> float: ...
    @property
    def payload_offset(self) -> tuple[float, float, float]: ...
    @property
    def payload_radius(self) -> float: ...


@lru_cache(maxsize=8)  # every world of a batch loads the same model
def with_payload(
    urdf_text: str, parent: str, mass: float, offset: Sequence[float], radius: float
) -> str:
    """The URDF with a solid-sphere payload link ``payload`` fixed to ``parent`` at ``offset``
    (a hashable sequence, e.g. a tuple)."""
    root = ET.fromstring(urdf_text)
    if not any(link.get('name') == parent for link in root.iter('link')):
        raise ModelError(f'payload parent link {parent!r} is not in the URDF')
    inertia = sphere_inertia(mass, radius)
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


@dataclass(frozen=True)
class JointInfo:
    """One joint of a loaded robot, whatever the engine. A plant lists its robot's joints in link
    order, parents first: joint ``j`` of the list moves link ``j`` (the base link is -1)."""

    name: str
    link: str  # its child link
    parent: int  # its parent link's index (-1: the base link)
    revolute: bool  # else fixed
    lower: float  # position limits [rad]
    upper: float
    effort: float  # [N m]
    velocity: float  # [rad/s]


def urdf_joint_infos(urdf_text: str, links: Sequence[str], base: str) -> list[JointInfo]:
    """The joints of the URDF whose child links are ``links`` (an engine's link order, parents
    first, without the base link ``base``), each with its URDF ``<limit>`` (zeros where absent,
    URDF's defaults): the table for an engine that keeps the tree but not every limit."""
    index = {name: j for j, name in enumerate(links)}
    index[base] = -1
    by_child: dict[str, tuple[ET.Element, str]] = {}
    for joint in ET.fromstring(urdf_text).iter('joint'):
        child, parent = joint.find('child'), joint.find('parent')
        if child is None or parent is None:
            raise ModelError(f'URDF joint {joint.get("name")!r} lacks its parent or child link')
        by_child[child.get('link', '')] = (joint, parent.get('link', ''))
    out = []
    for name in links:
        if name not in by_child:
            raise ModelError(f"link {name!r} of the engine's model is no child link in the URDF")
        joint, parent_link = by_child[name]
        limit = joint.find('limit')
        attrs = {} if limit is None else limit.attrib
        lower, upper, effort, velocity = (
            float(attrs.get(k, 0.0)) for k in ('lower', 'upper', 'effort', 'velocity')
        )
        out.append(
            JointInfo(
                name=joint.get('name', ''),
                link=name,
                parent=index[parent_link],
                revolute=joint.get('type') in ('revolute', 'continuous'),
                lower=lower,
                upper=upper,
                effort=effort,
                velocity=velocity,
            )
        )
    return out


def index_of(indices: np.ndarray) -> slice | np.ndarray:
    """``indices`` as a slice where they are a contiguous run (a view: no copy), else as given."""
    i = np.asarray(indices)
    if len(i) and np.array_equal(i, np.arange(i[0], i[0] + len(i))):
        return slice(int(i[0]), int(i[0]) + len(i))
    return i


def block_of(indices: np.ndarray) -> tuple:
    """The square block ``indices`` x ``indices`` of a matrix, as slices where contiguous."""
    i = index_of(indices)
    return (i, i) if isinstance(i, slice) else np.ix_(i, i)


def subtree(joints: Sequence[JointInfo], link_index: Mapping[str, int], root: str) -> list[int]:
    """Link indices of ``root`` and all its descendants (links are numbered parents first)."""
    members = {link_index[root]}
    for j, joint in enumerate(joints):
        if joint.parent in members:
            members.add(j)
    return sorted(members)


@dataclass(frozen=True)
class JointTables:
    """Per-joint tables of one loaded robot. Arrays over the movable (revolute) joints are in
    the model's joint order (``joint_names``); ``arm`` and ``hold`` index into them."""

    link_index: dict[str, int]  # link name -> link index (base: -1), JointInfo's numbering
    movable: list[int]  # joint (= child link) index of each movable joint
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


def joint_tables(joints: Sequence[JointInfo], base_name: str, cfg: WorldConfig) -> JointTables:
    """The tables of a robot whose joints are ``joints`` (link order, :class:`JointInfo`) and
    whose base link is ``base_name``, for the config ``cfg``."""
    link_index = {joint.link: j for j, joint in enumerate(joints)}
    link_index[base_name] = -1
    movable = [j for j, joint in enumerate(joints) if joint.revolute]
    joint_names = tuple(joints[j].name for j in movable)
    lower = np.array([joints[j].lower for j in movable])
    upper = np.array([joints[j].upper for j in movable])
    effort_limits = np.array([joints[j].effort for j in movable])
    velocity_limits_all = np.array([joints[j].velocity for j in movable])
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
    upper_body = subtree(joints, link_index, cfg.base_link)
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


def arm_command(values: Sequence[float] | np.ndarray, n: int) -> np.ndarray:
    """An arm velocity command [rad/s] as a float array of ``n``: a wrong length or a
    non-finite value raises ``CommandError`` (drivers check with ``commands.check_command``
    first; a plant never steps on a bad command)."""
    cmd = np.asarray(values, dtype=float)
    if cmd.shape != (n,):
        raise CommandError(f'arm command must have {n} values, got {cmd.shape}')
    if not np.isfinite(cmd).all():
        raise CommandError(f'arm command must be finite, got {cmd.tolist()}')
    return cmd


class DelayedCommand:
    """The arm command a humanoid plant applies in a control period: checked (:func:`arm_command`),
    clamped to the arm's velocity limits, and ``transport_delay`` periods late (zero first)."""

    def __init__(self, velocity_limits: np.ndarray, transport_delay: int) -> None:
        self._limits, self._neg_limits = velocity_limits, -velocity_limits
        n = len(velocity_limits)
        self._pending = deque(np.zeros(n) for _ in range(transport_delay))

    def __call__(self, values: Sequence[float] | np.ndarray) -> np.ndarray:
        cmd = arm_command(values, len(self._limits))
        # np.minimum(np.maximum(.)) is np.clip's values without its Python overhead
        cmd = np.minimum(np.maximum(cmd, self._neg_limits), self._limits)
        if not self._pending:
            return cmd
        self._pending.append(cmd)
        return self._pending.popleft()
