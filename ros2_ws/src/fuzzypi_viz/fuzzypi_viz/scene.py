"""What a run looks like: the topics Foxglove draws, derived from the graph's own (ROS-free).

From the topic contract's messages (CDR bytes, as a recorder or a bridge receives them):

* ``/tf`` (``tf2_msgs/msg/TFMessage``), every step, from ``/joint_states`` and ``/torso/pose``
  of one stamp: world -> root and every movable joint;
* ``/tf_static`` (``tf2_msgs/msg/TFMessage``), once (latched): the fixed joints of the URDF;
* ``/robot_description`` (``std_msgs/msg/String``), once (latched): the URDF;
* ``/viz/markers`` (``visualization_msgs/msg/MarkerArray``), every step, from ``/ee/target`` and
  ``/ee/pose`` of one stamp: the desired and the measured end-effector, and the payload;
* ``/viz/ee_path`` (``visualization_msgs/msg/MarkerArray``), every ``path_period`` of the same:
  the desired and the measured path so far;
* ``/viz/torso_pitch`` (``std_msgs/msg/Float64``), every step, from ``/torso/pose``: the torso's
  forward lean [rad] (``fuzzypi_common.frames.torso_pitch``, as the analysis computes it).

The transforms are :mod:`fuzzypi_viz.transforms`'s. Every message carries the stamp of the step it
was derived from (the markers of the path: of its newest point).

Why no tf2_msgs package (there is no wheel of it here): a bag needs only the definition and the
CDR bytes of ``TFMessage``, and rosbags' Jazzy type store has both, with the upstream type hash;
the live bridge computes the same messages in its own process. So ``/tf`` is never published
over DDS, which keeps the lockstep graph's per-step traffic as it was, and no partial
``tf2_msgs`` overlay (a message without upstream's services and action) can shadow a real one
where a system ROS 2 is sourced. A bag stays readable by rosbag2, rosbags and Foxglove alike.

Messages are built from rosbags' Jazzy types (kept between steps, only their numbers change) and
serialized by its CDR serializer, except ``/tf``, the big one of every step: its frames are the
same at every step, so :class:`TFEncoder` writes its numbers into a fixed CDR layout, the bytes
rosbags writes (tested bit for bit), in a fraction of the time (``make bench``: bench_scene).
The schemas are the installed ``.msg`` files where the type is installed (as the recorder writes
every other topic), else rosbags' Jazzy definition. A message the scene cannot use
(undecodable, non-finite, a zero quaternion) is counted by reason in :attr:`Scene.rejected` and
nothing is derived from it.
"""

from __future__ import annotations

import struct
from collections.abc import Mapping
from dataclasses import dataclass
from functools import lru_cache
from typing import Any, NamedTuple

import numpy as np
from fuzzypi_common.frames import torso_pitch
from fuzzypi_common.parameters import RobotParameters, param, parse
from fuzzypi_common.paths import resolve_path
from fuzzypi_common.stamps import header_ns, split_ns

from fuzzypi_viz.errors import VizConfigError, VizInputError
from fuzzypi_viz.transforms import Frames, FrameTree

PACKAGE = 'fuzzypi_viz'

# The contract's topics the scene is made from.
JOINT_STATES = '/joint_states'
TORSO_POSE = '/torso/pose'
EE_POSE = '/ee/pose'
EE_TARGET = '/ee/target'
INPUT_TYPES = {
    JOINT_STATES: 'sensor_msgs/msg/JointState',
    TORSO_POSE: 'geometry_msgs/msg/PoseStamped',
    EE_POSE: 'geometry_msgs/msg/PoseStamped',
    EE_TARGET: 'geometry_msgs/msg/PointStamped',
}
PENDING = 64  # steps waiting for their other half; beyond, the oldest is dropped (counted)

TF_TYPE = 'tf2_msgs/msg/TFMessage'
MARKERS_TYPE = 'visualization_msgs/msg/MarkerArray'

# Marker colours (r, g, b, a): what Figs. 6-8 call desired and measured.
DESIRED_COLOR = (0.15, 0.75, 0.25, 1.0)
MEASURED_COLOR = (0.15, 0.45, 1.0, 1.0)
PAYLOAD_COLOR = (1.0, 0.55, 0.0, 0.85)
EE_DIAMETER = 0.03  # m: the end-effector spheres
PATH_WIDTH = 0.004  # m: the line strips of the paths


@dataclass(frozen=True)
class DerivedTopic:
    """A topic the scene makes: its type, and whether it is latched (sent once, kept)."""

    name: str
    msgtype: str
    latched: bool = False


TF = DerivedTopic('/tf', TF_TYPE)
TF_STATIC = DerivedTopic('/tf_static', TF_TYPE, latched=True)
DESCRIPTION = DerivedTopic('/robot_description', 'std_msgs/msg/String', latched=True)
MARKERS = DerivedTopic('/viz/markers', MARKERS_TYPE)
PATH = DerivedTopic('/viz/ee_path', MARKERS_TYPE)
PITCH = DerivedTopic('/viz/torso_pitch', 'std_msgs/msg/Float64')
DERIVED = {t.name: t for t in (TF, TF_STATIC, DESCRIPTION, MARKERS, PATH, PITCH)}


@dataclass(frozen=True)
class SceneParameters:
    """The scene's own parameters (``config/foxglove.yaml``, and the payload of
    ``config/sim.yaml`` with the run's ``payload_mass``); the robot's are ``RobotParameters``."""

    payload_mass: float = param(
        doc="the held payload [kg], as sim_node's (0: none, no marker)", minimum=0.0
    )
    payload_offset: tuple[float, float, float] = param(
        doc="the payload's centre in the ee_link frame [m], as sim_node's"
    )
    payload_radius: float = param(doc="the payload sphere's radius [m], as sim_node's", above=0.0)
    path_period: float = param(
        doc='sim seconds between two points of the drawn end-effector paths', above=0.0
    )
    path_points: int = param(doc='most points a drawn path keeps (then the oldest go)', minimum=2)


class Derived(NamedTuple):
    """One derived message: its topic, its CDR bytes and the stamp it carries [ns]."""

    topic: str
    data: bytes
    stamp_ns: int


@lru_cache(maxsize=1)
def type_store() -> Any:
    """rosbags' ROS 2 Jazzy type store: the definitions, hashes and CDR of every type here."""
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


@lru_cache(maxsize=32)
def definition(msgtype: str) -> str:
    """The ros2msg schema of ``msgtype``: the installed ``.msg`` texts (as the recorder writes
    for every topic), else, for a type with no package here (tf2_msgs), rosbags' Jazzy text."""
    from fuzzypi_bag.errors import DefinitionError
    from fuzzypi_bag.msgdefs import complete_definition

    try:
        return complete_definition(msgtype)
    except DefinitionError:
        return type_store().generate_msgdef(msgtype, ros_version=2)[0]


def type_hash(msgtype: str) -> str:
    """The RIHS01 type hash of ``msgtype`` (what DDS discovery reports for an installed type)."""
    return type_store().hash_rihs01(msgtype)


def serialize(message: Any, msgtype: str) -> bytes:
    return bytes(type_store().serialize_cdr(message, msgtype))


class TFEncoder:
    """CDR of a ``tf2_msgs/msg/TFMessage`` whose transforms always join the same frames.

    The layout (XCDR1 little endian, as ROS 2 writes it: a 4-byte encapsulation header, then
    every primitive aligned to its size from the end of that header) is fixed by the frame
    names, so it is laid out once; each step writes the stamp and the 7 numbers of every
    transform into their places.
    """

    def __init__(self, parents: tuple[str, ...], children: tuple[str, ...]) -> None:
        out = bytearray(b'\x00\x01\x00\x00')  # CDR_LE, no options
        stamps, values = [], []

        def align(n: int) -> None:
            out.extend(b'\x00' * (-(len(out) - 4) % n))

        def string(text: str) -> None:
            data = text.encode() + b'\x00'
            align(4)
            out.extend(struct.pack('<I', len(data)) + data)

        align(4)
        out.extend(struct.pack('<I', len(parents)))
        for parent, child in zip(parents, children, strict=True):
            align(4)
            stamps.append(len(out))
            out.extend(bytes(8))  # builtin_interfaces/Time: int32 sec, uint32 nanosec
            string(parent)  # header.frame_id
            string(child)  # child_frame_id
            align(8)
            values.append(len(out))
            out.extend(bytes(56))  # translation x, y, z; rotation x, y, z, w (float64)
        self._buffer = out
        self._bytes = np.frombuffer(out, dtype=np.uint8)
        self._stamps = np.array(stamps)[:, None] + np.arange(8)
        self._values = np.array(values)[:, None] + np.arange(56)
        self._rows = np.empty((len(values), 7), dtype='<f8')

    def encode(self, translations: np.ndarray, rotations: np.ndarray, stamp_ns: int) -> bytes:
        """The message's bytes with these (n, 3) translations, (n, 4) rotations and stamp."""
        sec, nanosec = split_ns(stamp_ns)
        self._rows[:, :3] = translations
        self._rows[:, 3:] = rotations
        stamp = np.frombuffer(struct.pack('<iI', sec, nanosec), dtype=np.uint8)
        self._bytes[self._stamps] = stamp
        self._bytes[self._values] = self._rows.view(np.uint8)
        return bytes(self._buffer)


class Scene:
    """Derives the scene's topics from the contract's messages; see the module docstring.

    >>> scene = Scene.from_values(values)          # robot.yaml + sim.yaml + foxglove.yaml
    >>> scene.static(stamp_ns)                     # [Derived] of /robot_description, /tf_static
    >>> scene.feed('/joint_states', cdr_bytes)     # [Derived] it completed (often none)
    """

    inputs = frozenset(INPUT_TYPES)

    def __init__(self, robot: RobotParameters, params: SceneParameters, urdf_text: str) -> None:
        self.robot = robot
        self.params = params
        self.urdf_text = urdf_text
        self.tree = FrameTree.from_urdf_text(
            urdf_text, world_frame=robot.world_frame, base_link=robot.base_link
        )
        if robot.ee_link not in self.tree.links:
            raise VizConfigError(f'ee_link: {robot.ee_link!r} is not a link of the robot')
        self.rejected: dict[str, int] = {}
        self._types = type_store().types
        self._states: dict[int, list] = {}  # stamp -> [JointState, PoseStamped]
        self._ee: dict[int, list] = {}  # stamp -> [target PointStamped, pose PoseStamped]
        self._tf_messages: dict[tuple, tuple[Any, Any, list]] = {}
        self._tf_encoders: dict[tuple, TFEncoder] = {}
        self._next_path_ns: int | None = None
        self._path_period_ns = round(params.path_period * 1e9)
        self._markers, self._marker_stamp, self._ee_markers = self._marker_array()
        self._path, self._path_stamp = self._path_array()

    @classmethod
    def from_values(cls, values: Mapping[str, Any]) -> Scene:
        """A scene from parameter values (a node's, or YAML read by
        ``fuzzypi_experiments.params``); a bad value raises :class:`VizConfigError` naming it."""
        robot = parse(RobotParameters, values, VizConfigError)
        params = parse(SceneParameters, values, VizConfigError)
        path = resolve_path(robot.urdf_path, PACKAGE)
        try:
            text = path.read_text()
        except OSError as exc:
            raise VizConfigError(f'urdf_path: cannot read {path}: {exc}') from None
        return cls(robot, params, text)

    # ------------------------------------------------------------------ messages
    def _time(self, ns: int = 0) -> Any:
        sec, nanosec = split_ns(ns)
        return self._types['builtin_interfaces/msg/Time'](sec=sec, nanosec=nanosec)

    def _header(self, stamp: Any, frame_id: str) -> Any:
        return self._types['std_msgs/msg/Header'](stamp=stamp, frame_id=frame_id)

    def _tf_message(self, frames: Frames, stamp_ns: int) -> Any:
        """A TFMessage of ``frames`` (one per list of frames, reused: only numbers change)."""
        T = self._types
        key = (frames.parents, frames.children)
        cached = self._tf_messages.get(key)
        if cached is None:
            stamp = self._time()  # one Time object shared by every header of the message
            transforms = [
                T['geometry_msgs/msg/TransformStamped'](
                    header=self._header(stamp, parent),
                    child_frame_id=child,
                    transform=T['geometry_msgs/msg/Transform'](
                        translation=T['geometry_msgs/msg/Vector3'](x=0.0, y=0.0, z=0.0),
                        rotation=T['geometry_msgs/msg/Quaternion'](x=0.0, y=0.0, z=0.0, w=1.0),
                    ),
                )
                for parent, child in zip(frames.parents, frames.children, strict=True)
            ]
            cached = (T[TF_TYPE](transforms=transforms), stamp, transforms)
            if len(self._tf_messages) < 16:
                self._tf_messages[key] = cached
        message, stamp, transforms = cached
        stamp.sec, stamp.nanosec = split_ns(stamp_ns)
        for ts, (tx, ty, tz), (rx, ry, rz, rw) in zip(
            transforms, frames.translations.tolist(), frames.rotations.tolist(), strict=True
        ):
            t, r = ts.transform.translation, ts.transform.rotation
            t.x, t.y, t.z = tx, ty, tz
            r.x, r.y, r.z, r.w = rx, ry, rz, rw
        return message

    def _tf_bytes(self, frames: Frames, stamp_ns: int) -> bytes:
        key = (frames.parents, frames.children)
        encoder = self._tf_encoders.get(key)
        if encoder is None:
            encoder = TFEncoder(*key)
            if len(self._tf_encoders) < 16:
                self._tf_encoders[key] = encoder
        return encoder.encode(frames.translations, frames.rotations, stamp_ns)

    def _marker(
        self, ns: str, marker_id: int, kind: int, header: Any, color: tuple, scale: float
    ) -> Any:
        T = self._types
        return T['visualization_msgs/msg/Marker'](
            header=header,
            ns=ns,
            id=marker_id,
            type=kind,
            action=0,  # ADD
            pose=T['geometry_msgs/msg/Pose'](
                position=T['geometry_msgs/msg/Point'](x=0.0, y=0.0, z=0.0),
                orientation=T['geometry_msgs/msg/Quaternion'](x=0.0, y=0.0, z=0.0, w=1.0),
            ),
            scale=T['geometry_msgs/msg/Vector3'](x=scale, y=scale, z=scale),
            color=T['std_msgs/msg/ColorRGBA'](r=color[0], g=color[1], b=color[2], a=color[3]),
            lifetime=T['builtin_interfaces/msg/Duration'](sec=0, nanosec=0),  # 0: forever
            frame_locked=False,
            points=[],
            colors=[],
            texture_resource='',
            texture=T['sensor_msgs/msg/CompressedImage'](
                header=self._header(self._time(), ''), format='', data=np.zeros(0, np.uint8)
            ),
            uv_coordinates=[],
            text='',
            mesh_resource='',
            mesh_file=T['visualization_msgs/msg/MeshFile'](filename='', data=np.zeros(0, np.uint8)),
            mesh_use_embedded_materials=False,
        )

    def _marker_array(self) -> tuple[Any, Any, list]:
        """/viz/markers: desired and measured end-effector (world), the payload (ee_link)."""
        M = self._types['visualization_msgs/msg/Marker']
        stamp = self._time()
        world = self._header(stamp, self.robot.world_frame)
        desired = self._marker('ee_desired', 0, M.SPHERE, world, DESIRED_COLOR, EE_DIAMETER)
        measured = self._marker('ee_measured', 0, M.SPHERE, world, MEASURED_COLOR, EE_DIAMETER)
        markers = [desired, measured]
        p = self.params
        if p.payload_mass > 0:
            # Frame-locked to the flange, so it moves with /tf exactly as the sim's payload link.
            payload = self._marker(
                'payload',
                0,
                M.SPHERE,
                self._header(stamp, self.robot.ee_link),
                PAYLOAD_COLOR,
                2.0 * p.payload_radius,
            )
            payload.frame_locked = True
            pos = payload.pose.position
            pos.x, pos.y, pos.z = p.payload_offset
            markers.append(payload)
        array = self._types[MARKERS_TYPE](markers=markers)
        return array, stamp, [desired.pose.position, measured.pose.position]

    def _path_array(self) -> tuple[Any, Any]:
        """/viz/ee_path: the desired and the measured path as two line strips."""
        M = self._types['visualization_msgs/msg/Marker']
        stamp = self._time()
        world = self._header(stamp, self.robot.world_frame)
        strips = [
            self._marker('ee_path_desired', 0, M.LINE_STRIP, world, DESIRED_COLOR, PATH_WIDTH),
            self._marker('ee_path_measured', 0, M.LINE_STRIP, world, MEASURED_COLOR, PATH_WIDTH),
        ]
        return self._types[MARKERS_TYPE](markers=strips), stamp

    # ------------------------------------------------------------------ API
    def static(self, stamp_ns: int) -> list[Derived]:
        """The latched messages: the robot description and the fixed joints' transforms."""
        description = self._types['std_msgs/msg/String'](data=self.urdf_text)
        static = self._tf_message(self.tree.static_frames(), stamp_ns)
        return [
            Derived(DESCRIPTION.name, serialize(description, DESCRIPTION.msgtype), stamp_ns),
            Derived(TF_STATIC.name, serialize(static, TF_TYPE), stamp_ns),
        ]

    def feed(self, topic: str, data: bytes | memoryview) -> list[Derived]:
        """Take one message of an input topic; return what it completed (possibly nothing).
        A message the scene cannot use is counted in :attr:`rejected`, never raised."""
        try:
            msgtype = INPUT_TYPES[topic]
        except KeyError:
            return []
        try:
            try:
                msg = type_store().deserialize_cdr(bytes(data), msgtype)
            except Exception as exc:  # rosbags raises several kinds for foreign bytes
                raise VizInputError(f'{topic}: cannot decode ({type(exc).__name__})') from None
            stamp = header_ns(msg)
            if topic in (JOINT_STATES, TORSO_POSE):
                return self._pair(self._states, stamp, topic == TORSO_POSE, msg, self._on_state)
            return self._pair(self._ee, stamp, topic == EE_POSE, msg, self._on_ee)
        except VizInputError as exc:
            reason = str(exc)
            self.rejected[reason] = self.rejected.get(reason, 0) + 1
            return []

    def _pair(self, pending: dict, stamp: int, slot: int, msg: Any, complete) -> list[Derived]:
        """Pair two messages of one stamp; call ``complete(stamp, first, second)`` once both are
        in, then forget every older stamp (the graph's stamps only grow)."""
        entry = pending.setdefault(stamp, [None, None])
        entry[slot] = msg
        if entry[0] is None or entry[1] is None:
            while len(pending) > PENDING:
                del pending[min(pending)]
                self.rejected['unpaired'] = self.rejected.get('unpaired', 0) + 1
            return []
        for old in [s for s in pending if s <= stamp]:
            del pending[old]
        return complete(stamp, entry[0], entry[1])

    def _on_state(self, stamp: int, joints: Any, torso: Any) -> list[Derived]:
        p, o = torso.pose.position, torso.pose.orientation
        frames = self.tree.frames(
            joints.name, joints.position, (p.x, p.y, p.z), (o.x, o.y, o.z, o.w)
        )
        pitch = self._types['std_msgs/msg/Float64'](data=float(torso_pitch(o.x, o.y, o.z, o.w)))
        return [
            Derived(TF.name, self._tf_bytes(frames, stamp), stamp),
            Derived(PITCH.name, serialize(pitch, PITCH.msgtype), stamp),
        ]

    def _on_ee(self, stamp: int, target: Any, pose: Any) -> list[Derived]:
        desired = (target.point.x, target.point.y, target.point.z)
        p = pose.pose.position
        measured = (p.x, p.y, p.z)
        if not np.all(np.isfinite([*desired, *measured])):
            raise VizInputError('end-effector: a position is not finite')
        self._marker_stamp.sec, self._marker_stamp.nanosec = split_ns(stamp)
        for point, value in zip(self._ee_markers, (desired, measured), strict=True):
            point.x, point.y, point.z = value
        out = [Derived(MARKERS.name, serialize(self._markers, MARKERS_TYPE), stamp)]
        if self._next_path_ns is None or stamp >= self._next_path_ns:
            self._next_path_ns = stamp + self._path_period_ns
            Point = self._types['geometry_msgs/msg/Point']
            for strip, (x, y, z) in zip(self._path.markers, (desired, measured), strict=True):
                strip.points.append(Point(x=x, y=y, z=z))
                del strip.points[: -self.params.path_points]
            self._path_stamp.sec, self._path_stamp.nanosec = split_ns(stamp)
            out.append(Derived(PATH.name, serialize(self._path, MARKERS_TYPE), stamp))
        return out
