"""The driver contract's messages, built from a :class:`~fuzzypi_sim.state.WorldState`.

One function per published thing: :func:`pose_message`, :func:`momentum_message`,
:func:`joint_state_message`, :func:`imu_message`, :func:`twist_message` (a step's state topics
beside its ``/clock``, all stamped with the step's integer-ns stamp; the pose, twist and momentum
also go to ``/truth/torso/*``),
:func:`support_messages` (``/support/cop``, ``/support/polygon``: the balance read-out of a plant
that has one) and :func:`diagnostics_message` (``/diagnostics``). Frames and units are those of
the top-level README's driver contract. :class:`StateTopics` publishes a step's messages.
"""

from __future__ import annotations

import time

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from fuzzypi_common.qos import contract_publisher
from fuzzypi_common.stamps import set_stamp
from geometry_msgs.msg import (
    Point32,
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


def pose_message(state: WorldState, t: Time, world_frame: str) -> PoseStamped:
    """The torso's pose (world frame)."""
    pose = PoseStamped()
    pose.header.stamp, pose.header.frame_id = t, world_frame
    p, o = pose.pose.position, pose.pose.orientation
    p.x, p.y, p.z = (float(v) for v in state.torso_position)
    o.x, o.y, o.z, o.w = (float(v) for v in state.torso_orientation)
    return pose


def momentum_message(state: WorldState, t: Time, world_frame: str) -> Vector3Stamped:
    """The upper body's angular momentum: world-aligned axes (frame_id = the world frame), about
    the torso origin."""
    momentum = Vector3Stamped()
    momentum.header.stamp, momentum.header.frame_id = t, world_frame
    v = momentum.vector
    v.x, v.y, v.z = (float(x) for x in state.angular_momentum)
    return momentum


def joint_state_message(state: WorldState, t: Time) -> JointState:
    joints = JointState()
    joints.header.stamp = t
    joints.name = list(state.joint_names)
    joints.position = state.positions.tolist()
    joints.velocity = state.velocities.tolist()
    joints.effort = state.efforts.tolist()
    return joints


def imu_message(state: WorldState, t: Time, base_link: str, orientation) -> Imu:
    """The torso IMU in ``base_link``; ``orientation``: the torso pose's (a Quaternion)."""
    imu = Imu()
    imu.header.stamp, imu.header.frame_id = t, base_link
    imu.orientation = orientation
    w, a = imu.angular_velocity, imu.linear_acceleration
    w.x, w.y, w.z = (float(v) for v in state.imu_angular_velocity)
    a.x, a.y, a.z = (float(v) for v in state.imu_linear_acceleration)
    return imu


def twist_message(state: WorldState, t: Time, world_frame: str) -> TwistStamped:
    """The torso frame's origin velocity and angular velocity, both in world axes."""
    twist = TwistStamped()
    twist.header.stamp, twist.header.frame_id = t, world_frame
    linear, angular = state.torso_twist
    tl, ta = twist.twist.linear, twist.twist.angular
    tl.x, tl.y, tl.z = (float(x) for x in linear)
    ta.x, ta.y, ta.z = (float(x) for x in angular)
    return twist


def support_messages(
    state: WorldState, stamp_ns: int, world_frame: str
) -> tuple[PointStamped, PolygonStamped] | None:
    """The centre of pressure and the support polygon of one step (world frame, on the ground;
    NaN / empty without ground contact), or None for a plant without a balance read-out."""
    if state.cop is None or state.support_polygon is None:
        return None
    t = set_stamp(Time(), stamp_ns)
    cop = PointStamped()
    cop.header.stamp, cop.header.frame_id = t, world_frame
    cop.point.x, cop.point.y, cop.point.z = (float(v) for v in state.cop)
    polygon = PolygonStamped()
    polygon.header.stamp, polygon.header.frame_id = t, world_frame
    polygon.polygon.points = [
        Point32(x=float(x), y=float(y), z=0.0) for x, y in state.support_polygon
    ]
    return cop, polygon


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
        self.world_frame, self.base_link = world_frame, base_link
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
        t = set_stamp(Time(), stamp_ns)
        self.clock.publish(Clock(clock=t))
        pose = pose_message(state, t, self.world_frame)
        if self.pose is not None:
            self.pose.publish(pose)
        momentum = momentum_message(state, t, self.world_frame)
        if self.momentum is not None:
            self.momentum.publish(momentum)
        self.joints.publish(joint_state_message(state, t))
        self.imu.publish(imu_message(state, t, self.base_link, pose.pose.orientation))
        twist = twist_message(state, t, self.world_frame)
        if self.twist is not None:  # an IK input only with torso_compensation on
            self.twist.publish(twist)
        self.truth_pose.publish(pose)
        self.truth_momentum.publish(momentum)
        self.truth_twist.publish(twist)
        support = support_messages(state, stamp_ns, self.world_frame)
        if support is not None:
            self.cop.publish(support[0])
            self.polygon.publish(support[1])
