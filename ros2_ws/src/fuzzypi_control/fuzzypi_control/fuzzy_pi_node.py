"""fuzzy_pi_node: the PI / Fuzzy-PI end-effector controller on the graph (a thin adapter).

Subscribes ``/ee/pose`` (geometry_msgs/PoseStamped) and ``/torso/angular_momentum``
(geometry_msgs/Vector3Stamped), pairs them by identical stamp (one control step), runs
``controllers.EndEffectorController`` and publishes, once per paired step and with its stamp,
``/fuzzy_pi/cmd_vel`` (TwistStamped, world frame, linear = the command, angular = 0),
``/ee/target`` (PointStamped) and ``/fuzzy_pi/state`` (fuzzypi_msgs/FuzzyPIState).

Lockstep rules: every pair is answered; a pair with the last step's stamp is recomputed and
answered again; inputs older than the last answered step are rejected and counted; a pair with
a NaN/inf is rejected and counted, and the answer is a zero-velocity command (so a lockstep
simulator never waits). Parameters: ``config/fuzzy_pi.yaml`` (validated by
``controllers.config_from_parameters``, shared with the in-process batch runner); a malformed
one stops the node at start with an error naming the key (exit code 1).
"""

from __future__ import annotations

import sys

import rclpy
from fuzzypi_msgs.msg import FuzzyPIAxis, FuzzyPIState
from geometry_msgs.msg import PointStamped, PoseStamped, TwistStamped, Vector3Stamped
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

from fuzzypi_control.controllers import (
    ControllerConfigError,
    ControlOutput,
    EndEffectorController,
    Mode,
    Status,
    config_from_parameters,
)

# Lockstep: the simulator waits for the answer to every step, so nothing may be dropped.
STEP_QOS = QoSProfile(
    depth=10, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST
)


def stamp_ns(msg) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


class FuzzyPINode(Node):
    def __init__(self) -> None:
        # Every parameter comes from the params files; one validator (config_from_parameters)
        # checks them here and in the batch runner alike, naming any missing or bad key.
        super().__init__('fuzzy_pi_node', automatically_declare_parameters_from_overrides=True)
        params = {name: p.value for name, p in self.get_parameters_by_prefix('').items()}
        self.config = config_from_parameters(params)
        self.controller = EndEffectorController(self.config)
        self.frame_id = str(params.get('world_frame') or 'world')
        self.max_pending = int(params.get('max_pending', 20))
        if self.max_pending < 1:
            raise ControllerConfigError(f'max_pending: must be >= 1, got {self.max_pending}')
        self.unpaired = 0  # inputs dropped without a partner or older than the last step
        self._poses: dict[int, PoseStamped] = {}
        self._momenta: dict[int, Vector3Stamped] = {}
        self._last_ns: int | None = None

        self.cmd_pub = self.create_publisher(TwistStamped, '/fuzzy_pi/cmd_vel', STEP_QOS)
        self.target_pub = self.create_publisher(PointStamped, '/ee/target', STEP_QOS)
        self.state_pub = self.create_publisher(FuzzyPIState, '/fuzzy_pi/state', STEP_QOS)
        self.create_subscription(PoseStamped, '/ee/pose', self._on_pose, STEP_QOS)
        self.create_subscription(
            Vector3Stamped, '/torso/angular_momentum', self._on_momentum, STEP_QOS
        )
        cfg = self.config
        self.get_logger().info(
            f'mode {cfg.mode.value}, kp {cfg.kp}, ki {cfg.ki}, anti-windup '
            f'{cfg.anti_windup.value}, speed limit {cfg.speed_limit} m/s, feed-forward '
            f'{cfg.feedforward}, trajectory {cfg.trajectory.duration:.2f} s'
        )

    @property
    def rejected(self) -> int:
        return self.unpaired + self.controller.rejected

    def _on_pose(self, msg: PoseStamped) -> None:
        self._arrive(stamp_ns(msg), msg, self._poses)

    def _on_momentum(self, msg: Vector3Stamped) -> None:
        self._arrive(stamp_ns(msg), msg, self._momenta)

    def _arrive(self, ns: int, msg, store: dict) -> None:
        if self._last_ns is not None and ns < self._last_ns:
            self.unpaired += 1
            self.get_logger().warn(
                f'input older than the last step ({ns} ns < {self._last_ns} '
                f'ns) rejected; {self.rejected} rejected so far',
                throttle_duration_sec=1.0,
            )
            return
        store[ns] = msg
        if ns in self._poses and ns in self._momenta:
            self._step(ns, self._poses.pop(ns), self._momenta.pop(ns))
        self._drop_stale()

    def _drop_stale(self) -> None:
        for store in (self._poses, self._momenta):
            for ns in sorted(store):
                if (self._last_ns is not None and ns < self._last_ns) or len(
                    store
                ) > self.max_pending:
                    del store[ns]
                    self.unpaired += 1

    def _step(self, ns: int, pose: PoseStamped, momentum: Vector3Stamped) -> None:
        p, h = pose.pose.position, momentum.vector
        out = self.controller.update(ns * 1e-9, (p.x, p.y, p.z), (h.x, h.y, h.z))
        if out.status is Status.REJECTED_OLD:
            return
        self._last_ns = ns
        if out.status is Status.REJECTED_NONFINITE:
            self.get_logger().warn(
                f'non-finite input at stamp {ns} ns: holding zero velocity; '
                f'{self.rejected} rejected so far',
                throttle_duration_sec=1.0,
            )
        stamp = pose.header.stamp
        cmd = TwistStamped()
        cmd.header.stamp, cmd.header.frame_id = stamp, self.frame_id
        cmd.twist.linear.x, cmd.twist.linear.y, cmd.twist.linear.z = map(float, out.velocity)
        self.cmd_pub.publish(cmd)
        if self.controller.started:
            target = PointStamped()
            target.header.stamp, target.header.frame_id = stamp, self.frame_id
            target.point.x, target.point.y, target.point.z = out.desired
            self.target_pub.publish(target)
        self.state_pub.publish(self._state(out, stamp))

    def _state(self, out: ControlOutput, stamp) -> FuzzyPIState:
        msg = FuzzyPIState()
        msg.header.stamp, msg.header.frame_id = stamp, self.frame_id
        msg.mode = FuzzyPIState.MODE_FUZZY_PI if out.mode is Mode.FUZZY_PI else FuzzyPIState.MODE_PI
        msg.set_names = list(out.set_names)
        msg.trajectory_time = float(out.trajectory_time)
        msg.rejected_inputs = self.rejected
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


def main(args=None) -> int:
    # Executor: FUZZYPI_EXECUTOR (fuzzypi_control.executor; default single-threaded).
    from fuzzypi_control.executor import ExecutorChoiceError, make_executor, spin

    rclpy.init(args=args)
    try:
        executor = make_executor()
        node = FuzzyPINode()
    except (ControllerConfigError, ExecutorChoiceError) as exc:
        rclpy.logging.get_logger('fuzzy_pi_node').fatal(f'bad configuration: {exc}')
        rclpy.try_shutdown()
        return 1
    try:
        spin(node, executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
