"""The messages the controller side publishes, built from what the ROS-free cores return.

One function per message: ``/ee/pose`` and ``/arm_controller/commands`` (``ik_node``),
``/fuzzy_pi/cmd_vel``, ``/ee/target`` and ``/fuzzy_pi/state`` (``fuzzy_pi_node``); used by the
nodes and by ``replay_check``, which compares what they build with what a bag recorded.
"""

from __future__ import annotations

from fuzzypi_common.stamps import set_stamp
from fuzzypi_msgs.msg import FuzzyPIAxis, FuzzyPIState
from geometry_msgs.msg import PointStamped, PoseStamped, TwistStamped
from std_msgs.msg import Float64MultiArray

from fuzzypi_control.controllers import ControlOutput, Mode
from fuzzypi_control.kinematics import quaternion_from_matrix


def ee_pose_message(stamp: int, T, frame_id: str) -> PoseStamped:
    """``/ee/pose`` of step ``stamp`` from the world end-effector transform (4x4)."""
    msg = PoseStamped()
    set_stamp(msg.header.stamp, stamp)
    msg.header.frame_id = frame_id
    p = msg.pose.position
    p.x, p.y, p.z = (float(v) for v in T[:3, 3])
    o = msg.pose.orientation
    o.x, o.y, o.z, o.w = (float(v) for v in quaternion_from_matrix(T[:3, :3]))
    return msg


def command_message(qdot) -> Float64MultiArray:
    return Float64MultiArray(data=[float(v) for v in qdot])


def cmd_vel_message(out: ControlOutput, stamp: int, frame_id: str) -> TwistStamped:
    msg = TwistStamped()
    set_stamp(msg.header.stamp, stamp)
    msg.header.frame_id = frame_id
    msg.twist.linear.x, msg.twist.linear.y, msg.twist.linear.z = map(float, out.velocity)
    return msg


def target_message(out: ControlOutput, stamp: int, frame_id: str) -> PointStamped:
    msg = PointStamped()
    set_stamp(msg.header.stamp, stamp)
    msg.header.frame_id = frame_id
    msg.point.x, msg.point.y, msg.point.z = out.desired
    return msg


def state_message(out: ControlOutput, stamp: int, frame_id: str, rejected: int) -> FuzzyPIState:
    msg = FuzzyPIState()
    set_stamp(msg.header.stamp, stamp)
    msg.header.frame_id = frame_id
    msg.mode = FuzzyPIState.MODE_FUZZY_PI if out.mode is Mode.FUZZY_PI else FuzzyPIState.MODE_PI
    msg.set_names = list(out.set_names)
    msg.trajectory_time = float(out.trajectory_time)
    msg.rejected_inputs = rejected
    msg.status = FuzzyPIState.STATUS_ACTIVE if out.enabled else FuzzyPIState.STATUS_HOLDING
    axes = []
    for a in out.axes:
        m = FuzzyPIAxis()
        m.name = a.name
        m.desired, m.measured, m.error = a.desired, a.measured, a.error
        m.error_integral, m.error_change = a.error_integral, a.error_change
        m.momentum_change = a.momentum_change
        m.error_membership = list(a.error_membership)
        m.momentum_membership = list(a.momentum_membership)
        m.rule_strength = list(a.rule_strength)
        m.adaptive, m.kp, m.ki = a.adaptive, a.kp, a.ki
        m.feedforward, m.command, m.saturated = a.feedforward, a.command, a.saturated
        axes.append(m)
    msg.axes = axes
    return msg
