"""The ROS side shared by ``sim_node`` and ``mock_driver``: topics, timing modes, reset, counters.

A driver node owns a *plant* (``HumanoidWorld`` or ``KinematicArm``: ``reset()``, ``step(q_dot)``,
``state()``, ``joint_names``, ``velocity_limits``, ``close()``) and honours the driver contract of
``fuzzypi_sim/README.md``: it publishes the state of control step k stamped t_k = k *
control_period, and takes ``/arm_controller/commands`` (std_msgs/Float64MultiArray, rad/s,
``arm_joints`` order, reliable) as a ros2_control JointGroupVelocityController does.

Timing modes (parameter ``mode``):

* ``lockstep``: wait (wall clock) until the graph is there, publish step 0, then for each step
  wait for the one command that answers it, step the plant, publish the next step. No answer
  within ``lockstep_resend_timeout`` wall seconds: warn and publish the same state again.
  A command that comes when none is awaited is counted as unexpected and ignored.
* ``realtime``: step every ``control_period`` of wall time with the latest valid command; the
  watchdog zeroes the arm when no valid command *arrived* for ``command_timeout`` s (0 = off).

Bad commands (wrong length, NaN/inf) are rejected and counted, and the arm gets zero velocity
(in lockstep that still answers the step); over-limit values are clamped and counted.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np
import rclpy
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped, Vector3Stamped
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from fuzzypi_sim.commands import CommandCounters, CommandWatchdog, Verdict, check_command
from fuzzypi_sim.config import ARM_JOINTS
from fuzzypi_sim.errors import SimConfigError, SimError
from fuzzypi_sim.state import WorldState

# State and command topics: reliable, keep_last 10 (a lockstep graph must not drop a message).
STATE_QOS = QoSProfile(
    depth=10,
    history=HistoryPolicy.KEEP_LAST,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
COMMAND_TOPIC = '/arm_controller/commands'
EXIT_FALLEN = 3  # exit code when the robot fell in a run with stop_after
GRAPH_GRACE_TICKS = 3  # lockstep start: the graph must be complete on 3 ticks (0.2 s) in a row


class Plant(Protocol):
    joint_names: tuple[str, ...]
    velocity_limits: np.ndarray

    def reset(self) -> WorldState: ...
    def step(self, arm_velocity_command: np.ndarray) -> WorldState: ...
    def state(self) -> WorldState: ...
    def close(self) -> None: ...


@dataclass(frozen=True)
class DriverParams:
    """The timing and framing parameters every driver node has."""

    mode: str
    control_period: float
    lockstep_resend_timeout: float
    command_timeout: float
    stop_after: float
    world_frame: str
    base_link: str
    arm_joints: tuple[str, ...]
    lockstep_min_subscribers: int = 1

    def __post_init__(self) -> None:
        if self.mode not in ('lockstep', 'realtime'):
            raise SimConfigError(f"mode must be 'lockstep' or 'realtime', got {self.mode!r}")
        if not math.isfinite(self.command_timeout) or self.command_timeout < 0:
            raise SimConfigError(
                f'command_timeout must be >= 0 s (0 disables the watchdog), got '
                f'{self.command_timeout}'
            )
        if not self.lockstep_resend_timeout > 0:
            raise SimConfigError(
                f'lockstep_resend_timeout must be > 0 s, got {self.lockstep_resend_timeout}'
            )
        if self.stop_after < 0:
            raise SimConfigError(f'stop_after must be >= 0 s (0 = forever), got {self.stop_after}')
        if not self.arm_joints:
            raise SimConfigError("'arm_joints' parameter is empty")
        if self.lockstep_min_subscribers < 1:
            raise SimConfigError(
                f'lockstep_min_subscribers must be >= 1, got {self.lockstep_min_subscribers}'
            )


def stamp(step: int, period_ns: int) -> Time:
    ns = step * period_ns
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


class DriverNode(Node):
    """A robot driver node around one plant; ``make_plant(node)`` declares its own parameters."""

    def __init__(self, name: str, make_plant: Callable[[Node], Plant], **node_kwargs) -> None:
        super().__init__(name, **node_kwargs)
        if self.get_parameter('use_sim_time').value:
            # The driver *is* the clock: on sim time its own wall-clock timers would wait for a
            # /clock that only it publishes.
            self.get_logger().warning('use_sim_time is true; a driver runs on wall time, ignoring')
            self.set_parameters([Parameter('use_sim_time', Parameter.Type.BOOL, False)])
        self.params = self._declare_driver_params()
        self.plant = make_plant(self)
        p = self.params
        self._period_ns = round(p.control_period * 1e9)
        self._steps_per_s = max(1, round(1.0 / p.control_period))
        self._limits = np.asarray(self.plant.velocity_limits, dtype=float)
        self.counters = CommandCounters()
        self.exit_code: int | None = None
        self._offset = 0  # steps before the last reset: stamps keep increasing across resets
        self._state = self.plant.state()
        self._started = False
        self._graph_ticks = 0
        self._awaiting = False
        self._fallen = False
        self._published_at = 0.0
        self._published_wall_ns = 0  # system clock, the clock of DDS reception timestamps
        self._progress_wall = time.monotonic()
        self._progress_step = 0
        self._rt_command = np.zeros(len(self._limits))
        self._watchdog = CommandWatchdog(p.command_timeout)
        self._watchdog_tripped = False

        self._pub_clock = self.create_publisher(Clock, '/clock', STATE_QOS)
        self._pub_joints = self.create_publisher(JointState, '/joint_states', STATE_QOS)
        self._pub_imu = self.create_publisher(Imu, '/imu/torso', STATE_QOS)
        self._pub_momentum = self.create_publisher(
            Vector3Stamped, '/torso/angular_momentum', STATE_QOS
        )
        self._pub_pose = self.create_publisher(PoseStamped, '/torso/pose', STATE_QOS)
        self._pub_diag = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self._sub_cmd = self.create_subscription(
            Float64MultiArray, COMMAND_TOPIC, self._on_command, STATE_QOS
        )
        self.create_service(Trigger, '~/reset', self._on_reset)
        self.create_timer(1.0, self._publish_diagnostics)
        if p.mode == 'lockstep':
            self.create_timer(0.1, self._lockstep_tick)
        else:
            self._started = True
            self._publish_state()
            self.create_timer(p.control_period, self._realtime_tick)
        self.get_logger().info(
            f'{p.mode} driver ready: {len(self.plant.joint_names)} joints, arm '
            f'{list(p.arm_joints)}, control_period {p.control_period} s, stop_after '
            f'{p.stop_after or "never"}, command_timeout {p.command_timeout} s'
        )

    # ---- parameters ---------------------------------------------------------------------------
    def _declare_driver_params(self) -> DriverParams:
        d = self.declare_parameter
        # Dynamic typing on the numbers: `-p stop_after:=10` (an integer) is as good as 10.0.
        loose = ParameterDescriptor(dynamic_typing=True)
        return DriverParams(
            mode=d('mode', 'lockstep').value,
            control_period=float(d('control_period', 0.004, loose).value),
            lockstep_resend_timeout=float(d('lockstep_resend_timeout', 2.0, loose).value),
            command_timeout=float(d('command_timeout', 0.1, loose).value),
            stop_after=float(d('stop_after', 0.0, loose).value),
            world_frame=d('world_frame', 'world').value,
            base_link=d('base_link', 'torso').value,
            arm_joints=tuple(d('arm_joints', list(ARM_JOINTS)).value),
            lockstep_min_subscribers=int(d('lockstep_min_subscribers', 1).value),
        )

    # ---- lockstep -----------------------------------------------------------------------------
    def _graph_missing(self) -> list[str]:
        missing = []
        if self._sub_cmd.get_publisher_count() < 1:
            missing.append(f'a publisher on {COMMAND_TOPIC}')
        n = self.params.lockstep_min_subscribers
        for pub, topic in (
            (self._pub_joints, '/joint_states'),
            (self._pub_momentum, '/torso/angular_momentum'),
        ):
            if pub.get_subscription_count() < n:
                missing.append(f'{n} subscriber(s) on {topic}')
        return missing

    def _lockstep_tick(self) -> None:
        """Wall-clock timer: start once the graph is there; re-publish an unanswered step."""
        if not self._started:
            missing = self._graph_missing()
            if missing:
                self._graph_ticks = 0
                self.get_logger().info(
                    f'lockstep: waiting for {", ".join(missing)}', throttle_duration_sec=2.0
                )
                return
            # Our side has matched the peers; give their side (the command publisher matching
            # our subscription) a few ticks too, or the answer to step 0 may go nowhere.
            self._graph_ticks += 1
            if self._graph_ticks < GRAPH_GRACE_TICKS:
                return
            self.get_logger().info('lockstep: graph complete, publishing step 0')
            self._started = True
            self._publish_state()
            return
        if (
            self._awaiting
            and time.monotonic() - self._published_at > self.params.lockstep_resend_timeout
        ):
            self.get_logger().warning(
                f'lockstep: no command for step {self._offset + self._state.step} within '
                f'{self.params.lockstep_resend_timeout} s, publishing it again'
            )
            self._publish_state()

    # ---- commands -----------------------------------------------------------------------------
    def _on_command(self, msg: Float64MultiArray, info: dict) -> None:
        arrival = time.monotonic()
        # A command the middleware received before the awaited state was even published cannot
        # answer it: it is a second answer to an earlier (re-published) state. Dropping it keeps
        # the lockstep pipeline from shifting by one step.
        received = info.get('received_timestamp', 0) if isinstance(info, dict) else 0
        stale = 0 < received < self._published_wall_ns and time.time_ns() - received < 10**10
        if self.params.mode == 'lockstep' and (not self._awaiting or stale):
            self.counters.unexpected += 1
            self.get_logger().warning(
                f'command while none is awaited (unexpected: {self.counters.unexpected}), ignored',
                throttle_duration_sec=1.0,
            )
            return
        check = check_command(msg.data, self._limits)
        self.counters.count(check.verdict)
        if check.verdict != Verdict.OK:
            self.get_logger().warning(
                f'{"rejected" if check.verdict.rejected else "clamped"} arm command: '
                f'{check.reason} ({self.counters.summary()})',
                throttle_duration_sec=1.0,
            )
        if self.params.mode == 'lockstep':
            self._awaiting = False
            self._advance(check.velocities)
        else:
            self._rt_command = check.velocities
            if not check.verdict.rejected:
                self._watchdog.feed(arrival)

    # ---- realtime -----------------------------------------------------------------------------
    def _realtime_tick(self) -> None:
        if self._fallen or self.exit_code is not None:
            return
        if self._watchdog.expired(time.monotonic()):
            if not self._watchdog_tripped and self._watchdog.fed:
                self.get_logger().warning(
                    f'watchdog: no valid command for {self.params.command_timeout} s, arm '
                    f'velocities zeroed'
                )
            elif not self._watchdog_tripped:
                self.get_logger().info('watchdog: no command yet, the arm holds still')
            self._watchdog_tripped = True
            command = np.zeros(len(self._limits))
        else:
            if self._watchdog_tripped:
                self.get_logger().info('watchdog: commands are back')
            self._watchdog_tripped = False
            command = self._rt_command
        self._advance(command)

    # ---- stepping and publishing --------------------------------------------------------------
    def _advance(self, velocities: np.ndarray) -> None:
        if self._fallen or self.exit_code is not None:
            return
        self._state = self.plant.step(velocities)
        step = self._offset + self._state.step
        if step % self._steps_per_s == 0:
            self._log_progress(step)
        if self._state.fallen:
            self._fallen = True
            self.get_logger().error(
                f'the robot fell at sim_time={step * self.params.control_period:.3f} s: '
                f'stepping stopped (call ~/reset to stand it up again)'
            )
            self._publish_diagnostics()
            if self.params.stop_after > 0:
                self.exit_code = EXIT_FALLEN
            return
        if self.params.stop_after > 0 and step * self._period_ns >= round(
            self.params.stop_after * 1e9
        ):
            self._publish_state(await_answer=False)
            self.get_logger().info(
                f'finished: sim_time={step * self.params.control_period:.3f} s reached '
                f'stop_after; commands {self.counters.summary()}'
            )
            self.exit_code = 0
            return
        self._publish_state()

    def _log_progress(self, step: int) -> None:
        now = time.monotonic()
        sim = (step - self._progress_step) * self.params.control_period
        rtf = sim / max(now - self._progress_wall, 1e-9)
        self._progress_wall, self._progress_step = now, step
        self.get_logger().info(
            f'sim_time={step * self.params.control_period:.3f} rtf={rtf:.2f} '
            f'commands {self.counters.summary()}'
        )

    def _publish_state(self, await_answer: bool = True) -> None:
        s, p = self._state, self.params
        t = stamp(self._offset + s.step, self._period_ns)
        self._published_wall_ns = time.time_ns()
        self._pub_clock.publish(Clock(clock=t))

        pose = PoseStamped()
        pose.header.stamp, pose.header.frame_id = t, p.world_frame
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = (
            float(v) for v in s.torso_position
        )
        o = pose.pose.orientation
        o.x, o.y, o.z, o.w = (float(v) for v in s.torso_orientation)
        self._pub_pose.publish(pose)

        imu = Imu()
        imu.header.stamp, imu.header.frame_id = t, p.base_link
        imu.orientation = pose.pose.orientation
        w, a = imu.angular_velocity, imu.linear_acceleration
        w.x, w.y, w.z = (float(v) for v in s.imu_angular_velocity)
        a.x, a.y, a.z = (float(v) for v in s.imu_linear_acceleration)
        self._pub_imu.publish(imu)

        momentum = Vector3Stamped()
        # Axes are world-aligned (frame_id = world frame); the reference point is the torso origin.
        momentum.header.stamp, momentum.header.frame_id = t, p.world_frame
        v = momentum.vector
        v.x, v.y, v.z = (float(x) for x in s.angular_momentum)
        self._pub_momentum.publish(momentum)

        joints = JointState()
        joints.header.stamp = t
        joints.name = list(s.joint_names)
        joints.position = s.positions.tolist()
        joints.velocity = s.velocities.tolist()
        joints.effort = s.efforts.tolist()
        self._pub_joints.publish(joints)

        self._published_at = time.monotonic()
        self._awaiting = await_answer and self.params.mode == 'lockstep'

    def _publish_diagnostics(self) -> None:
        step = self._offset + self._state.step
        status = DiagnosticStatus(
            name=f'{self.get_name()}: robot',
            hardware_id=self.get_name(),
            level=DiagnosticStatus.ERROR if self._fallen else DiagnosticStatus.OK,
            message='fallen' if self._fallen else 'standing',
        )
        values = {
            'sim_time': f'{step * self.params.control_period:.3f}',
            'mode': self.params.mode,
            'started': str(self._started).lower(),
            **{f'commands_{v.name.lower()}': str(n) for v, n in self.counters.by_verdict.items()},
            'commands_unexpected': str(self.counters.unexpected),
            'watchdog_tripped': str(self._watchdog_tripped).lower(),
        }
        status.values = [KeyValue(key=k, value=val) for k, val in values.items()]
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = stamp(step, self._period_ns)
        self._pub_diag.publish(msg)

    # ---- reset --------------------------------------------------------------------------------
    def _on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        self._offset += self._state.step + 1
        self._state = self.plant.reset()
        self._fallen = False
        self._rt_command = np.zeros(len(self._limits))
        step = self._offset + self._state.step
        self.get_logger().info(f'reset: initial stance restored at step {step}')
        if self._started and self.exit_code is None:
            self._publish_state()
        response.success = True
        response.message = f'initial stance restored; next state is step {step}'
        return response

    def destroy_node(self) -> None:
        self.plant.close()
        super().destroy_node()


def run(name: str, make_plant: Callable[[Node], Plant], args: list[str] | None = None) -> int:
    """Start one driver node and spin it until Ctrl-C, or until it finished (exit code).

    Single-threaded executor: rclpy 7.1's EventsExecutor cannot call ``_on_command``, which takes
    the message info (measured by benchmarks/bench_graph.py).
    """
    rclpy.init(args=args)
    node = None
    try:
        try:
            node = DriverNode(name, make_plant)
        except (SimError, ParameterException, ValueError, TypeError) as err:
            # A bad parameter (value, type, URDF): say which, exit non-zero, no traceback.
            rclpy.logging.get_logger(name).fatal(f'cannot start: {err}')
            return 2
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        while rclpy.ok() and node.exit_code is None:
            executor.spin_once(timeout_sec=0.1)
        return node.exit_code or 0
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
