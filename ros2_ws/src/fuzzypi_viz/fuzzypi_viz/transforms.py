"""The robot's frame transforms, from its URDF, its joint positions and its base pose (ROS-free).

What ``robot_state_publisher`` computes, for a robot whose base floats: one transform per URDF
joint from its parent link's frame to its child link's, and one from the world to the root link.

* A movable joint, from its parent to its child link: ``origin · motion(q)``, the URDF joint
  convention; a revolute or continuous joint turns by ``q`` about its axis (in the joint frame),
  a prismatic one slides by ``q`` along it. Sent every step (``/tf``).
* A fixed joint: ``origin``, once (``/tf_static``).
* The world to the root link (``pelvis``, the floating base): the driver measures the pose of
  ``base_link`` (the torso, ``/torso/pose``), not the root's, so
  ``T_world_root = T_world_base · T_root_base(q)⁻¹``, with ``T_root_base`` the joints between them
  (``waist_yaw``). Where ``base_link`` is the root, the measured pose is the transform itself.

Rotations are unit quaternions ``(x, y, z, w)`` (geometry_msgs order); all the movable joints of
one step are computed at once (numpy), since the recorder does this at every control step.
``tests/test_foxglove_scene.py`` checks every link against yourdfpy's forward kinematics and the
arm's chain against the project's own (``fuzzypi_control.kinematics.ArmKinematics``, eq. 1),
both to 1e-9.
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from fuzzypi_control.kinematics import KinematicsError, matrix_from_pose, quaternion_from_matrix

from fuzzypi_viz.errors import VizConfigError, VizInputError

MOVING = ('revolute', 'continuous', 'prismatic')


@dataclass(frozen=True)
class Joint:
    """One URDF joint: ``parent -> child`` is ``origin`` (4x4) then the motion along ``axis``."""

    name: str
    kind: str  # revolute | continuous | prismatic | fixed
    parent: str
    child: str
    origin: np.ndarray
    axis: np.ndarray  # unit vector in the joint frame

    def matrix(self, q: float) -> np.ndarray:
        """``parent -> child`` at position ``q`` [rad or m] as a 4x4 transform."""
        motion = np.eye(4)
        if self.kind == 'prismatic':
            motion[:3, 3] = self.axis * q
        elif self.kind != 'fixed':
            x, y, z = self.axis
            K = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
            motion[:3, :3] += np.sin(q) * K + (1.0 - np.cos(q)) * (K @ K)  # Rodrigues
        return self.origin @ motion


@dataclass(frozen=True)
class Frames:
    """The transforms of one step: ``parents[i] -> children[i]`` is ``translations[i]`` (m) and
    ``rotations[i]`` (x, y, z, w). The world -> root transform, when it could be computed, is
    the first entry."""

    parents: tuple[str, ...]
    children: tuple[str, ...]
    translations: np.ndarray  # (n, 3)
    rotations: np.ndarray  # (n, 4)


@dataclass(frozen=True)
class _Plan:
    """Where the joints of one ``/joint_states`` name list are, computed once per list."""

    message_index: np.ndarray  # positions in the message of the movable joints it names
    joint_index: np.ndarray  # the same joints in FrameTree.movable
    root_path: tuple[int, ...] | None  # message positions of the root -> base joints (None: one
    # of them is not in the message, so world -> root cannot be computed)
    parents: tuple[str, ...]
    children: tuple[str, ...]


def quaternion_multiply(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Hamilton products ``p ⊗ q`` of (n, 4) arrays of ``(x, y, z, w)`` quaternions."""
    px, py, pz, pw = p.T
    qx, qy, qz, qw = q.T
    return np.stack(
        [
            pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx,
            pw * qz + px * qy - py * qx + pz * qw,
            pw * qw - px * qx - py * qy - pz * qz,
        ],
        axis=1,
    )


class FrameTree:
    """The links of one URDF as a tree of frames below ``world_frame``.

    ``base_link`` is the link whose world pose the driver measures (``/torso/pose``).
    """

    def __init__(self, joints: Sequence[Joint], *, world_frame: str, base_link: str) -> None:
        children = {j.child for j in joints}
        links = children | {j.parent for j in joints}
        roots = sorted(links - children)
        if len(roots) != 1:
            raise VizConfigError(f'urdf: expected one root link, found {roots or "none"}')
        if len(children) != len(joints):
            raise VizConfigError('urdf: a link has more than one parent joint')
        self.root = roots[0]
        if base_link not in links:
            raise VizConfigError(f'base_link: {base_link!r} is not a link of the robot')
        if world_frame in links:
            raise VizConfigError(f'world_frame: {world_frame!r} is also a link of the robot')
        for j in joints:
            if j.kind not in (*MOVING, 'fixed'):
                raise VizConfigError(f'urdf: joint {j.name!r} is {j.kind}; not supported here')
        self.world_frame = world_frame
        self.base_link = base_link
        self.links = frozenset(links)
        self.fixed = tuple(j for j in joints if j.kind == 'fixed')
        self.movable = tuple(j for j in joints if j.kind != 'fixed')
        self._by_name = {j.name: i for i, j in enumerate(self.movable)}
        by_child = {j.child: j for j in joints}
        path = []
        link = base_link
        while link != self.root:
            path.append(by_child[link])
            link = by_child[link].parent
        self.root_path = tuple(reversed(path))  # root -> ... -> base_link
        m = self.movable
        self._t_origin = np.array([j.origin[:3, 3] for j in m]).reshape(-1, 3)
        self._q_origin = np.array([quaternion_from_matrix(j.origin[:3, :3]) for j in m]).reshape(
            -1, 4
        )
        self._axis = np.array([j.axis for j in m]).reshape(-1, 3)
        self._slide = np.array([j.origin[:3, :3] @ j.axis for j in m]).reshape(-1, 3)
        self._prismatic = np.array([j.kind == 'prismatic' for j in m], dtype=bool)
        self._plans: dict[tuple[str, ...], _Plan] = {}

    @classmethod
    def from_urdf_text(cls, text: str, *, world_frame: str, base_link: str) -> FrameTree:
        """The tree of a URDF document (yourdfpy reads it; meshes are never loaded)."""
        import yourdfpy  # only construction needs it

        try:
            urdf = yourdfpy.URDF.load(
                io.BytesIO(text.encode()),
                build_scene_graph=False,
                load_meshes=False,
                build_collision_scene_graph=False,
            )
            robot = urdf.robot
        except Exception as exc:  # yourdfpy raises lxml, ValueError, TypeError, ...
            raise VizConfigError(f'urdf: cannot read the robot description: {exc}') from None
        if robot is None or not robot.links:
            raise VizConfigError('urdf: the robot description has no links')
        joints = []
        for j in robot.joints:
            axis = np.array([1.0, 0.0, 0.0] if j.axis is None else j.axis, dtype=float)
            norm = np.linalg.norm(axis)
            if j.type != 'fixed' and not norm > 0:
                raise VizConfigError(f'urdf: joint {j.name!r} has a zero axis')
            origin = np.eye(4) if j.origin is None else np.asarray(j.origin, dtype=float)
            joints.append(Joint(j.name, j.type, j.parent, j.child, origin, axis / (norm or 1.0)))
        if not joints:  # a single link: the root is the base, nothing moves
            raise VizConfigError('urdf: the robot has no joints')
        return cls(joints, world_frame=world_frame, base_link=base_link)

    def static_frames(self) -> Frames:
        """The fixed joints, parent -> child (``/tf_static``)."""
        f = self.fixed
        return Frames(
            tuple(j.parent for j in f),
            tuple(j.child for j in f),
            np.array([j.origin[:3, 3] for j in f]).reshape(-1, 3),
            np.array([quaternion_from_matrix(j.origin[:3, :3]) for j in f]).reshape(-1, 4),
        )

    def _plan(self, names: tuple[str, ...]) -> _Plan:
        if len(set(names)) != len(names):
            raise VizInputError('joint_states: a joint name repeats')
        where = {name: i for i, name in enumerate(names)}
        pairs = [(where[j.name], i) for i, j in enumerate(self.movable) if j.name in where]
        message_index = np.array([p[0] for p in pairs], dtype=int)
        joint_index = np.array([p[1] for p in pairs], dtype=int)
        moving_path = [j for j in self.root_path if j.kind != 'fixed']
        root_path = None
        if all(j.name in where for j in moving_path):
            root_path = tuple(where[j.name] for j in moving_path)
        head = (self.world_frame,) if root_path is not None else ()
        root = (self.root,) if root_path is not None else ()
        plan = _Plan(
            message_index,
            joint_index,
            root_path,
            head + tuple(self.movable[i].parent for i in joint_index),
            root + tuple(self.movable[i].child for i in joint_index),
        )
        if len(self._plans) < 16:  # a driver sends one name list; a bound for a confused one
            self._plans[names] = plan
        return plan

    def frames(
        self,
        names: Sequence[str],
        positions: Sequence[float],
        base_position: Sequence[float],
        base_orientation: Sequence[float],
    ) -> Frames:
        """The transforms of one step: the joints ``names`` at ``positions`` (a JointState's
        fields; joints of the robot it does not name are left out, names it has that the robot
        lacks are ignored) and ``base_link`` at the measured world pose (position, quaternion
        x, y, z, w). Raises :class:`VizInputError` for a bad message."""
        key = tuple(names)
        plan = self._plans.get(key) or self._plan(key)
        q_all = np.asarray(positions, dtype=float)
        if q_all.shape != (len(key),):
            raise VizInputError('joint_states: names and positions differ in length')
        q = q_all[plan.message_index]
        if not np.all(np.isfinite(q)):
            raise VizInputError('joint_states: a position is not finite')
        idx = plan.joint_index
        prismatic = self._prismatic[idx]
        angle = np.where(prismatic, 0.0, q)
        half = 0.5 * angle
        turn = np.empty((len(idx), 4))
        turn[:, :3] = self._axis[idx] * np.sin(half)[:, None]
        turn[:, 3] = np.cos(half)
        rotations = quaternion_multiply(self._q_origin[idx], turn)
        translations = self._t_origin[idx] + self._slide[idx] * np.where(prismatic, q, 0.0)[:, None]
        if plan.root_path is None:
            return Frames(plan.parents, plan.children, translations, rotations)
        try:
            T_world_base = matrix_from_pose(base_position, base_orientation)
        except KinematicsError as exc:
            raise VizInputError(f'base pose: {exc}') from None
        T_root_base = np.eye(4)
        moving = iter(plan.root_path)
        for joint in self.root_path:
            T_root_base = T_root_base @ joint.matrix(
                0.0 if joint.kind == 'fixed' else q_all[next(moving)]
            )
        R, t = T_root_base[:3, :3], T_root_base[:3, 3]
        T_base_root = np.eye(4)
        T_base_root[:3, :3] = R.T
        T_base_root[:3, 3] = -R.T @ t
        T_world_root = T_world_base @ T_base_root
        return Frames(
            plan.parents,
            plan.children,
            np.vstack([T_world_root[:3, 3], translations]),
            np.vstack([quaternion_from_matrix(T_world_root[:3, :3]), rotations]),
        )
