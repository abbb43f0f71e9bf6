"""The driver contract's messages, built from a :class:`~fuzzypi_sim.state.WorldState`.

One function per published thing, each a step's CDR bytes (rclpy's publish of a message object
converts it field by field first, a cost on the driver's every step): :func:`clock_cdr`,
:func:`pose_cdr`, :func:`momentum_cdr`, :class:`JointStateCdr` (what the controllers answer
from), :func:`imu_cdr`, :func:`twist_cdr` (all stamped with the step's integer-ns stamp; the pose,
twist and momentum also go to ``/truth/torso/*``), :func:`support_cdr` (``/support/cop``,
``/support/polygon``: the balance read-out of a plant that has one); and
:func:`diagnostics_message` (``/diagnostics``, a message object, not sent every step). Frames and
units are those of docs/driver-contract.md. :class:`StateTopics` publishes a step's messages.
"""

from __future__ import annotations

import struct
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from fuzzypi_common.cdr import HEADER_LE, STAMP, padding, string_bytes
from fuzzypi_common.qos import contract_publisher
from fuzzypi_common.stamps import set_stamp, split_ns
from geometry_msgs.msg import (
    PointStamped,
    PolygonStamped,
    PoseStamped,
    TwistStamped,
    Vector3Stamped,
)
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.publisher import Publisher
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState

from fuzzypi_sim.driver_core import DriverStatus
from fuzzypi_sim.state import WorldState

# ---- the messages a controller answers from, serialized here --------------------------------
# rclpy's publish() of a message object converts it field by field before the middleware
# serializes it; publish() of bytes hands them on as they are. These build the bytes the
# middleware would (fuzzypi_common.cdr; tests read them back with rclpy's deserializer, to the
# bit).
_POSE = struct.Struct('<7d')  # Point, Quaternion (xyzw)
_VECTOR3 = struct.Struct('<3d')  # Vector3, Point
_TWIST = struct.Struct('<6d')  # linear, angular
_IMU = struct.Struct('<4d9d3d9d3d9d')  # orientation, angular velocity, acceleration, covariances
_NO_COVARIANCE = (0.0,) * 9


def clock_cdr(stamp_ns: int) -> bytes:
    """``rosgraph_msgs/Clock`` of ``stamp_ns``."""
    return HEADER_LE + STAMP.pack(*split_ns(stamp_ns))


class StampedCdr:
    """A message that starts with a ``std_msgs/Header`` of a fixed ``frame_id``: the header's
    bytes after the stamp, up to the body's first field (aligned to ``body_alignment``)."""

    def __init__(self, frame_id: str, body_alignment: int) -> None:
        frame, end = string_bytes(frame_id, STAMP.size)
        pad = padding(end, body_alignment)
        self._frame = frame + pad
        self.body_offset = end + len(pad)  # where the body starts, from the start of the data

    def __call__(self, stamp_ns: int, *body: bytes) -> bytes:
        return b''.join((HEADER_LE, STAMP.pack(*split_ns(stamp_ns)), self._frame, *body))


def pose_cdr(header: StampedCdr, stamp_ns: int, state: WorldState) -> bytes:
    """``geometry_msgs/PoseStamped``: the torso's pose (world frame); ``header`` with
    ``body_alignment`` 8."""
    return header(stamp_ns, _POSE.pack(*state.torso_position, *state.torso_orientation))


def momentum_cdr(header: StampedCdr, stamp_ns: int, state: WorldState) -> bytes:
    """``geometry_msgs/Vector3Stamped``: the upper body's angular momentum, world-aligned axes
    (frame_id = the world frame), about the torso origin."""
    return header(stamp_ns, _VECTOR3.pack(*state.angular_momentum))


class JointStateCdr:
    """``sensor_msgs/JointState`` (frame_id empty) of the joints ``names``: the names' bytes
    made once, each step's positions, velocities and efforts (one per name) put after them."""

    def __init__(self, names: tuple[str, ...]) -> None:
        self.names = names
        self._header = StampedCdr('', 4)
        offset = self._header.body_offset
        parts = [struct.pack('<I', len(names))]
        offset += 4
        for name in names:
            part, offset = string_bytes(name, offset)
            parts.append(part)
        self._names = b''.join(parts)
        # Before each of the three sequences of doubles: padding to 4, its length, padding to 8.
        self._before: list[bytes] = []
        for _ in range(3):
            pad = padding(offset, 4)
            offset += len(pad) + 4
            pad8 = padding(offset, 8) if names else b''
            offset += len(pad8) + 8 * len(names)
            self._before.append(pad + struct.pack('<I', len(names)) + pad8)

    def __call__(self, stamp_ns: int, state: WorldState) -> bytes:
        arrays = [
            np.ascontiguousarray(a, dtype='<f8')
            for a in (state.positions, state.velocities, state.efforts)
        ]
        n = len(self.names)
        if any(a.shape != (n,) for a in arrays):
            raise ValueError(
                f'a joint state of {n} names with arrays of {[a.shape for a in arrays]}'
            )
        body = [self._names]
        for before, a in zip(self._before, arrays, strict=True):
            body += (before, a.tobytes())
        return self._header(stamp_ns, *body)


def imu_cdr(header: StampedCdr, stamp_ns: int, state: WorldState) -> bytes:
    """``sensor_msgs/Imu`` of the torso IMU (``header``: ``base_link``, ``body_alignment`` 8):
    its orientation (the torso's, in the world), angular velocity and linear acceleration, every
    covariance 0 (unknown, as a default Imu says)."""
    return header(
        stamp_ns,
        _IMU.pack(
            *state.torso_orientation,
            *_NO_COVARIANCE,
            *state.imu_angular_velocity,
            *_NO_COVARIANCE,
            *state.imu_linear_acceleration,
            *_NO_COVARIANCE,
        ),
    )


def twist_cdr(header: StampedCdr, stamp_ns: int, state: WorldState) -> bytes:
    """``geometry_msgs/TwistStamped``: the torso frame's origin velocity and angular velocity,
    both in world axes (``header``: the world frame, ``body_alignment`` 8)."""
    linear, angular = state.torso_twist
    return header(stamp_ns, _TWIST.pack(*linear, *angular))


def support_cdr(
    point_header: StampedCdr, polygon_header: StampedCdr, stamp_ns: int, state: WorldState
) -> tuple[bytes, bytes] | None:
    """``geometry_msgs/PointStamped`` of the centre of pressure and ``PolygonStamped`` of the
    support polygon of one step (world frame, on the ground; NaN / empty without ground
    contact; ``point_header`` with ``body_alignment`` 8, ``polygon_header`` 4), or None for a
    plant without a balance read-out. The polygon's points are float32, as Point32 is."""
    if state.cop is None or state.support_polygon is None:
        return None
    points = [v for x, y in state.support_polygon for v in (x, y, 0.0)]
    polygon = struct.pack(f'<I{len(points)}f', len(points) // 3, *points)
    return point_header(stamp_ns, _VECTOR3.pack(*state.cop)), polygon_header(stamp_ns, polygon)


def diagnostics_message(name: str, status: DriverStatus) -> DiagnosticArray:
    """``/diagnostics`` of the driver node ``name``: OK ``standing`` or ERROR ``fallen``."""
    entry = DiagnosticStatus(
        name=f'{name}: robot',
        hardware_id=name,
        level=DiagnosticStatus.ERROR if status.fallen else DiagnosticStatus.OK,
        message='fallen' if status.fallen else 'standing',
    )
    entry.values = [KeyValue(key=k, value=val) for k, val in status.values.items()]
    msg = DiagnosticArray(status=[entry])
    set_stamp(msg.header.stamp, status.stamp_ns)
    return msg


TRUTH_POSE = '/truth/torso/pose'  # the simulator's ground truth, whatever torso_state says
TRUTH_MOMENTUM = '/truth/torso/angular_momentum'
TRUTH_TWIST = '/truth/torso/twist'
MOMENTUM = '/torso/angular_momentum'


class StateTopics:
    """A driver's state publishers (contract QoS) and the order a step goes out in.

    The torso's pose, twist and momentum go to ``/truth/torso/*`` always and, with
    ``torso_state: truth``, to ``/torso/pose``, ``/torso/twist`` and ``/torso/angular_momentum``
    too; with ``torso_state: estimator`` those three are ``estimator_node``'s."""

    def __init__(self, node: Node, torso_state: str, world_frame: str, base_link: str) -> None:
        self._world_header = StampedCdr(world_frame, 8)  # Pose, Vector3, Twist, PointStamped
        self._imu_header = StampedCdr(base_link, 8)
        self._polygon_header = StampedCdr(world_frame, 4)  # a sequence's length comes first
        self._joints_cdr: JointStateCdr | None = None
        self.clock = contract_publisher(node, Clock, '/clock')
        self.joints = contract_publisher(node, JointState, '/joint_states')
        self.imu = contract_publisher(node, Imu, '/imu/torso')
        self.truth_pose = contract_publisher(node, PoseStamped, TRUTH_POSE)
        self.truth_momentum = contract_publisher(node, Vector3Stamped, TRUTH_MOMENTUM)
        self.truth_twist = contract_publisher(node, TwistStamped, TRUTH_TWIST)
        self.momentum = self.pose = self.twist = None
        if torso_state == 'truth':
            self.momentum = contract_publisher(node, Vector3Stamped, MOMENTUM)
            self.pose = contract_publisher(node, PoseStamped, '/torso/pose')
            self.twist = contract_publisher(node, TwistStamped, '/torso/twist')
        # The balance read-out (centre of pressure, support polygon) of a plant that has one.
        self.cop = contract_publisher(node, PointStamped, '/support/cop')
        self.polygon = contract_publisher(node, PolygonStamped, '/support/polygon')

    def wait_for_all_acked(self, timeout_s: float) -> bool:
        """Wait (at most ``timeout_s`` in all) until every reliable subscriber has every message:
        a driver that exits right after its last step takes unacknowledged samples with it, and
        a recorder on a busy machine may not have the last state yet."""
        deadline = time.monotonic() + timeout_s
        publishers = [p for p in vars(self).values() if isinstance(p, Publisher)]
        return all(
            p.wait_for_all_acked(Duration(seconds=max(0.0, deadline - time.monotonic())))
            for p in publishers
        )

    def publish(self, stamp_ns: int, state: WorldState) -> None:
        # The clock first (a recorder stamps with it), then what the controllers answer from
        # (the answer's latency starts here; the joints last, they complete a step's inputs),
        # then the estimator's IMU, then the rest, while the controllers compute. Each message
        # is built just before it goes out: the controllers start on the first while the
        # next is built.
        self.clock.publish(clock_cdr(stamp_ns))
        pose = pose_cdr(self._world_header, stamp_ns, state)
        if self.pose is not None:
            self.pose.publish(pose)
        momentum = momentum_cdr(self._world_header, stamp_ns, state)
        if self.momentum is not None:
            self.momentum.publish(momentum)
        if self._joints_cdr is None or self._joints_cdr.names != tuple(state.joint_names):
            self._joints_cdr = JointStateCdr(tuple(state.joint_names))
        self.joints.publish(self._joints_cdr(stamp_ns, state))
        self.imu.publish(imu_cdr(self._imu_header, stamp_ns, state))
        twist = twist_cdr(self._world_header, stamp_ns, state)
        if self.twist is not None:  # an IK input only with torso_compensation on
            self.twist.publish(twist)
        self.truth_pose.publish(pose)
        self.truth_momentum.publish(momentum)
        self.truth_twist.publish(twist)
        support = support_cdr(self._world_header, self._polygon_header, stamp_ns, state)
        if support is not None:
            self.cop.publish(support[0])
            self.polygon.publish(support[1])
