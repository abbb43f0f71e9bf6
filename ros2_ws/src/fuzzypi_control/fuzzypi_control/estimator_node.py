"""estimator_node: the torso pose and momentum from what a real humanoid driver publishes.

A thin adapter around ``estimator.EstimatorStep`` (the estimate: ``estimator.TorsoEstimator``).
Subscribes ``/joint_states`` (sensor_msgs/JointState, every joint of the URDF with position and
velocity) and ``/imu/torso`` (sensor_msgs/Imu in ``imu_link``: orientation in world, angular
velocity in its axes), pairs them by identical stamp and publishes, for each pair and with its
stamp, ``/torso/pose`` (geometry_msgs/PoseStamped, world), ``/torso/twist``
(geometry_msgs/TwistStamped: the torso origin's velocity and the torso's angular velocity, world
axes) and ``/torso/angular_momentum`` (geometry_msgs/Vector3Stamped, world axes, about the torso
origin): what ik_node and fuzzy_pi_node consume. What it runs with is latched on
``~/effective_parameters``.

A step re-sent with the same stamp is recomputed (the same numbers), so a lockstep driver's
resend still gets one answer per state. A refused input (an older stamp, missing joints or
velocities, NaN, a zero quaternion, a foreign IMU frame) is counted and logged (throttled) and
gets no estimate: the node does not invent a torso state it cannot vouch for. The inputs are
subscribed only once ``/torso/pose`` and ``/torso/angular_momentum`` each have
``min_subscribers`` matched subscribers (a lockstep driver, waiting for a subscriber on
``/imu/torso``, then starts when the whole chain is there).
Parameters: config/robot.yaml (the robot) and config/estimator.yaml (schema
``estimator.EstimatorParameters``), all read at start: the feet are anchored at the first state.
"""

from __future__ import annotations

from fuzzypi_common.parameters import RobotParameters, names
from fuzzypi_common.qos import CONTRACT_QOS
from fuzzypi_common.stamps import header_ns, set_stamp
from geometry_msgs.msg import PoseStamped, TwistStamped, Vector3Stamped
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import Imu, JointState

from fuzzypi_control.config import read_urdf, robot_parameters
from fuzzypi_control.errors import RejectedInputError
from fuzzypi_control.estimator import Estimate, EstimatorParameters, estimator_step
from fuzzypi_control.executor import run_node
from fuzzypi_control.node_parameters import EffectiveParameters, declare_all, validate_changes

SCHEMAS = (RobotParameters, EstimatorParameters)
START_ONLY = frozenset(n for schema in SCHEMAS for n in names(schema))


def pose_message(stamp: int, estimate: Estimate, frame_id: str) -> PoseStamped:
    msg = PoseStamped()
    set_stamp(msg.header.stamp, stamp)
    msg.header.frame_id = frame_id
    p, o = msg.pose.position, msg.pose.orientation
    p.x, p.y, p.z = (float(v) for v in estimate.position)
    o.x, o.y, o.z, o.w = (float(v) for v in estimate.orientation)
    return msg


def momentum_message(stamp: int, estimate: Estimate, frame_id: str) -> Vector3Stamped:
    msg = Vector3Stamped()
    set_stamp(msg.header.stamp, stamp)
    msg.header.frame_id = frame_id  # world-aligned axes; the point is the torso origin
    v = msg.vector
    v.x, v.y, v.z = (float(x) for x in estimate.angular_momentum)
    return msg


def twist_message(stamp: int, estimate: Estimate, frame_id: str) -> TwistStamped:
    msg = TwistStamped()
    set_stamp(msg.header.stamp, stamp)
    msg.header.frame_id = frame_id  # world axes; the point is the torso origin
    v, w = msg.twist.linear, msg.twist.angular
    v.x, v.y, v.z = (float(x) for x in estimate.velocity)
    w.x, w.y, w.z = (float(x) for x in estimate.angular_velocity)
    return msg


class EstimatorNode(Node):
    def __init__(self) -> None:
        super().__init__('estimator_node')
        self.values = declare_all(self, SCHEMAS)
        robot = robot_parameters(self.values)
        urdf = read_urdf(robot)
        self.core = estimator_step(self.values, urdf)
        self.frame_id = robot.world_frame
        self._pub_pose = self.create_publisher(PoseStamped, '/torso/pose', CONTRACT_QOS)
        self._pub_momentum = self.create_publisher(
            Vector3Stamped, '/torso/angular_momentum', CONTRACT_QOS
        )
        self._pub_twist = self.create_publisher(TwistStamped, '/torso/twist', CONTRACT_QOS)
        EffectiveParameters(self).publish(self.values, {'urdf_path': urdf})
        # The inputs are subscribed once every output has its subscribers: a lockstep driver
        # waits for the estimator on /imu/torso, so it starts only when the estimate of its
        # first state has somewhere to go. Wall clock: on sim time no /clock comes before it.
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._waiting = self.create_timer(0.1, self._subscribe_when_heard, clock=steady)
        self.add_on_set_parameters_callback(
            lambda params: validate_changes(params, self.values, START_ONLY, lambda _: None)[0]
        )
        p = self.core.estimator.params
        self.get_logger().info(
            f'torso estimate from /joint_states and /imu/torso ({p.imu_link}): stance feet '
            f'{list(p.feet)} anchored at {list(p.anchor_xy)} m, ground z {p.ground_height} m, '
            f'payload {p.payload_mass} kg'
        )

    def _subscribe_when_heard(self) -> None:
        n = self.core.estimator.params.min_subscribers
        missing = [
            pub.topic_name
            for pub in (self._pub_pose, self._pub_momentum)
            if pub.get_subscription_count() < n
        ]
        if missing:
            self.get_logger().info(
                f'waiting for {n} subscriber(s) on {", ".join(missing)}', throttle_duration_sec=2.0
            )
            return
        self._waiting.cancel()
        self.create_subscription(JointState, '/joint_states', self._on_joint_state, CONTRACT_QOS)
        self.create_subscription(Imu, '/imu/torso', self._on_imu, CONTRACT_QOS)
        self.get_logger().info('outputs matched: estimating from /joint_states and /imu/torso')

    def _on_joint_state(self, msg: JointState) -> None:
        stamp = header_ns(msg)
        self._answer(stamp, self.core.joint_state, stamp, msg.name, msg.position, msg.velocity)

    def _on_imu(self, msg: Imu) -> None:
        o, w = msg.orientation, msg.angular_velocity
        stamp = header_ns(msg)
        self._answer(
            stamp,
            self.core.imu,
            stamp,
            msg.header.frame_id,
            (o.x, o.y, o.z, o.w),
            (w.x, w.y, w.z),
        )

    def _answer(self, stamp: int, arrive, *args) -> None:
        restarts = self.core.restarts
        try:
            estimate = arrive(*args)
        except RejectedInputError as exc:
            self.get_logger().warning(
                f'rejected: {exc} ({sum(self.core.rejected.values())} rejected so far)',
                throttle_duration_sec=1.0,
            )
            return
        finally:
            if self.core.restarts != restarts:
                self.get_logger().warning(
                    f"input at {stamp} ns: the driver's clock started again; the feet are "
                    f'anchored anew at its next state'
                )
        if estimate is not None:
            self._pub_pose.publish(pose_message(stamp, estimate, self.frame_id))
            self._pub_twist.publish(twist_message(stamp, estimate, self.frame_id))
            self._pub_momentum.publish(momentum_message(stamp, estimate, self.frame_id))


def main(args: list[str] | None = None) -> int:
    return run_node(EstimatorNode, 'estimator_node', args)


if __name__ == '__main__':
    raise SystemExit(main())
