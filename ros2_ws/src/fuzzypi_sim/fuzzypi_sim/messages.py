"""The driver contract's messages, built from a :class:`~fuzzypi_sim.state.WorldState`.

One function per published thing: :func:`state_messages` (``/clock``, ``/torso/pose``,
``/torso/twist``, ``/imu/torso``, ``/torso/angular_momentum``, ``/joint_states`` of one step, all
stamped with the step's integer-ns stamp; the pose, twist and momentum also go to
``/truth/torso/*``),
:func:`support_messages` (``/support/cop``, ``/support/polygon``: the balance read-out of a plant
that has one) and :func:`diagnostics_message` (``/diagnostics``). Frames and units are those of
the top-level README's driver contract.
"""

from __future__ import annotations

from typing import NamedTuple

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from fuzzypi_common.stamps import set_stamp
from geometry_msgs.msg import (
    Point32,
    PointStamped,
    PolygonStamped,
    PoseStamped,
    TwistStamped,
    Vector3Stamped,
)
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState

from fuzzypi_sim.driver_core import DriverStatus
from fuzzypi_sim.state import WorldState


class StateMessages(NamedTuple):
    """The messages of one step, in the order a driver publishes them (the clock first)."""

    clock: Clock
    pose: PoseStamped
    imu: Imu
    momentum: Vector3Stamped
    joints: JointState
    twist: TwistStamped


def state_messages(
    state: WorldState, stamp_ns: int, world_frame: str, base_link: str
) -> StateMessages:
    """The state topics of one step stamped ``stamp_ns``."""
    s = state
    t = set_stamp(Time(), stamp_ns)

    pose = PoseStamped()
    pose.header.stamp, pose.header.frame_id = t, world_frame
    pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = (
        float(v) for v in s.torso_position
    )
    o = pose.pose.orientation
    o.x, o.y, o.z, o.w = (float(v) for v in s.torso_orientation)

    imu = Imu()
    imu.header.stamp, imu.header.frame_id = t, base_link
    imu.orientation = pose.pose.orientation
    w, a = imu.angular_velocity, imu.linear_acceleration
    w.x, w.y, w.z = (float(v) for v in s.imu_angular_velocity)
    a.x, a.y, a.z = (float(v) for v in s.imu_linear_acceleration)

    momentum = Vector3Stamped()
    # Axes are world-aligned (frame_id = world frame); the reference point is the torso origin.
    momentum.header.stamp, momentum.header.frame_id = t, world_frame
    v = momentum.vector
    v.x, v.y, v.z = (float(x) for x in s.angular_momentum)

    twist = TwistStamped()
    # The torso frame's origin velocity and angular velocity, both in world axes.
    twist.header.stamp, twist.header.frame_id = t, world_frame
    linear, angular = s.torso_twist
    tl, ta = twist.twist.linear, twist.twist.angular
    tl.x, tl.y, tl.z = (float(x) for x in linear)
    ta.x, ta.y, ta.z = (float(x) for x in angular)

    joints = JointState()
    joints.header.stamp = t
    joints.name = list(s.joint_names)
    joints.position = s.positions.tolist()
    joints.velocity = s.velocities.tolist()
    joints.effort = s.efforts.tolist()
    return StateMessages(Clock(clock=t), pose, imu, momentum, joints, twist)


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
