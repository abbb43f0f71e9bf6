"""``ik_node``: joint states -> end-effector pose, Cartesian velocity -> joint velocity commands.

Subscribes ``/joint_states`` (sensor_msgs/JointState, the arm joints picked by name),
``/torso/pose`` (geometry_msgs/PoseStamped, world) and ``cmd_topic`` (geometry_msgs/TwistStamped,
world frame, linear = end-effector point velocity [m/s]; angular used only with ``full_pose``).
Publishes ``/ee/pose`` (PoseStamped, world) for each joint state, once the torso pose of the same
stamp is in, and ``/arm_controller/commands`` (std_msgs/Float64MultiArray, rad/s, ``arm_joints``
order) for each command, solved by :class:`fuzzypi_control.ik.IKSolver` on the latest joint state,
with its :class:`fuzzypi_control.ik.IKStatus` on ``~/status`` (std_msgs/Int8).

Lockstep rules: every input is answered; a stamp equal to the last one is recomputed (the sim may
resend a step), a strictly older one is rejected. A rejected input (out-of-order, unknown or
missing joints, size mismatch, NaN) is counted, logged (throttled) and answered with a zero
command, so a lockstep simulator never waits forever. With ``cmd_timeout`` > 0 a command stream
that stops (wall time since the last arrival) gets one zero command, then the node is quiet.
Parameters: config/robot.yaml (the robot) and config/ik.yaml (this node).
"""

from __future__ import annotations

import time
from collections import Counter, OrderedDict
from dataclasses import fields

import numpy as np
import rclpy
from geometry_msgs.msg import PoseStamped, TwistStamped
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, Int8

from fuzzypi_control.controllers import resolve_path
from fuzzypi_control.ik import IKConfig, IKConfigError, IKInputError, IKSolver, IKStatus
from fuzzypi_control.kinematics import (
    ArmKinematics,
    KinematicsError,
    matrix_from_pose,
    quaternion_from_matrix,
)

# Reliable keep_last 10 on every topic: a lockstep graph must not drop a message, and
# /arm_controller/commands is what a ros2_control JointGroupVelocityController expects.
QOS = QoSProfile(
    depth=10,
    history=HistoryPolicy.KEEP_LAST,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
_KEEP_STAMPS = 20  # torso poses / joint states kept for pairing by stamp


def _stamp_ns(header) -> int:
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


class RejectedInputError(Exception):
    """An input the node refuses; the message is the reason (also the counter's key)."""


class IKNode(Node):
    def __init__(self) -> None:
        super().__init__('ik_node')
        d = self.declare_parameter
        urdf = d('urdf_path', 'urdf/thor_rd.urdf').value
        self.world_frame = d('world_frame', 'world').value
        base = d('base_link', 'torso').value
        ee = d('ee_link', 'r_tool_flange').value
        joints = list(d('arm_joints', ['']).value)
        self.dt = float(d('control_period', 0.004).value)
        cmd_topic = d('cmd_topic', '/fuzzy_pi/cmd_vel').value
        loose = ParameterDescriptor(dynamic_typing=True)
        self.cmd_timeout = float(d('cmd_timeout', 0.0, loose).value)
        if not self.cmd_timeout >= 0:
            raise IKConfigError(f'cmd_timeout must be >= 0 (0 disables it), not {self.cmd_timeout}')
        if not self.dt > 0:
            raise IKConfigError(f'control_period must be > 0, not {self.dt}')
        self.kin = ArmKinematics.from_urdf(resolve_path(urdf), base, ee, joints)
        self.solver = IKSolver(self.kin, self._ik_config())
        self.joints = self.kin.joint_names

        self._poses: OrderedDict[int, np.ndarray] = OrderedDict()  # stamp -> T_world_torso
        self._states: OrderedDict[int, np.ndarray] = OrderedDict()  # stamp -> q (arm order)
        self._awaiting_pose: set[int] = set()  # joint-state stamps whose /ee/pose is not out yet
        self._last_state_stamp = -1
        self._last_cmd_stamp = -1
        self._last_cmd_arrival: float | None = None
        self.rejected: Counter[str] = Counter()
        self._last_status = IKStatus.NO_WARNING

        self._pub_pose = self.create_publisher(PoseStamped, '/ee/pose', QOS)
        self._pub_cmd = self.create_publisher(Float64MultiArray, '/arm_controller/commands', QOS)
        # Why the arm moved slower than commanded, one per solved command (IKStatus values, as
        # MoveIt Servo's ~/status): 0 ok, 1 velocity limit, 2 decelerating and 4 halted for a
        # singularity, 3 a joint saturated at a position limit.
        self._pub_status = self.create_publisher(Int8, '~/status', QOS)
        self.create_subscription(JointState, '/joint_states', self._on_joint_state, QOS)
        self.create_subscription(PoseStamped, '/torso/pose', self._on_torso_pose, QOS)
        self.create_subscription(TwistStamped, cmd_topic, self._on_command, QOS)
        # Wall clock on purpose: the timeout is about arrivals, and sim time stops with them.
        # 20 ms resolution: a 0.1 s timeout fires within 0.12 s.
        self.create_timer(0.02, self._check_timeout, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.add_on_set_parameters_callback(self._on_set_parameters)
        c = self.solver.config
        self.get_logger().info(
            f'IK on {base} -> {ee} ({len(self.joints)} joints), '
            f'{"6-D" if c.full_pose else "position"} task, {c.singular_value_mode} below '
            f'sigma {c.singular_value_threshold}, JLA k={c.jla_gain} p={c.jla_p}, commands from '
            f'{cmd_topic}, cmd_timeout {self.cmd_timeout} s'
        )

    def _ik_config(self) -> IKConfig:
        """Every field of ``IKConfig`` as a parameter of the same name (its default if unset)."""
        loose = ParameterDescriptor(dynamic_typing=True)  # `jla_gain: 1` is as good as 1.0
        params = {}
        for f in fields(IKConfig):
            default = getattr(IKConfig, f.name)
            if f.name == 'velocity_limits':  # [0.0] = the URDF's limits
                default = [0.0]
            params[f.name] = self.declare_parameter(f.name, default, loose).value
        return IKConfig.from_mapping(params)

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        """IK parameters and cmd_timeout may change at run time (validated as a whole); the robot
        model and the topics are read at start only."""
        ik_fields = {f.name for f in fields(IKConfig)}
        ik_changes, timeout = {}, self.cmd_timeout
        for p in params:
            if p.name in ik_fields:
                ik_changes[p.name] = p.value
            elif p.name == 'cmd_timeout':
                try:
                    timeout = float(p.value)
                except (TypeError, ValueError):
                    return SetParametersResult(successful=False, reason='cmd_timeout: a number')
                if not timeout >= 0:
                    return SetParametersResult(successful=False, reason='cmd_timeout must be >= 0')
            elif p.name != 'use_sim_time':
                return SetParametersResult(
                    successful=False, reason=f'{p.name} is read at start; restart ik_node'
                )
        if ik_changes:
            current = {f: self.get_parameter(f).value for f in ik_fields}
            try:
                solver = IKSolver(self.kin, IKConfig.from_mapping({**current, **ik_changes}))
            except IKConfigError as exc:
                return SetParametersResult(successful=False, reason=str(exc))
            self.solver = solver
        self.cmd_timeout = timeout
        return SetParametersResult(successful=True)

    # ------------------------------------------------------------------ inputs
    def _on_joint_state(self, msg: JointState) -> None:
        try:
            stamp = _stamp_ns(msg.header)
            if stamp < self._last_state_stamp:
                raise RejectedInputError('out-of-order joint state')
            q = self._arm_positions(msg)
        except RejectedInputError as exc:
            self._reject(str(exc))
            return
        self._last_state_stamp = stamp
        self._remember(self._states, stamp, q)
        self._awaiting_pose.add(stamp)
        self._publish_ee_pose(stamp)

    def _arm_positions(self, msg: JointState) -> np.ndarray:
        if len(msg.name) != len(msg.position):
            raise RejectedInputError('joint state names/positions size mismatch')
        index = {name: i for i, name in enumerate(msg.name)}
        if len(index) != len(msg.name):
            raise RejectedInputError('joint state with duplicate names')
        missing = [j for j in self.joints if j not in index]
        if missing:
            raise RejectedInputError(f'joint state without {missing}')
        q = np.array([msg.position[index[j]] for j in self.joints], float)
        if not np.all(np.isfinite(q)):
            raise RejectedInputError('non-finite arm joint position')
        return q

    def _on_torso_pose(self, msg: PoseStamped) -> None:
        p, o = msg.pose.position, msg.pose.orientation
        try:
            if msg.header.frame_id not in ('', self.world_frame):
                raise RejectedInputError(f'torso pose in frame {msg.header.frame_id!r}')
            T = matrix_from_pose((p.x, p.y, p.z), (o.x, o.y, o.z, o.w))
        except (KinematicsError, RejectedInputError) as exc:
            self._reject(f'bad torso pose: {exc}')
            return
        stamp = _stamp_ns(msg.header)
        self._remember(self._poses, stamp, T)
        self._publish_ee_pose(stamp)

    def _on_command(self, msg: TwistStamped) -> None:
        self._last_cmd_arrival = time.monotonic()
        try:
            qdot = self._solve(msg)
        except (RejectedInputError, IKInputError) as exc:
            self._reject(str(exc))
            return
        self._publish_command(qdot)

    def _solve(self, msg: TwistStamped) -> np.ndarray:
        stamp = _stamp_ns(msg.header)
        if stamp < self._last_cmd_stamp:
            raise RejectedInputError('out-of-order command')
        if msg.header.frame_id not in ('', self.world_frame):
            raise RejectedInputError(
                f'command in frame {msg.header.frame_id!r}, expected {self.world_frame!r}'
            )
        if not self._states:
            raise RejectedInputError('command before any joint state')
        self._last_cmd_stamp = stamp
        state_stamp, q = next(reversed(self._states.items()))
        T_wt = self._poses.get(state_stamp)
        if T_wt is None and self._poses:
            T_wt = next(reversed(self._poses.values()))  # realtime: the latest one
        if T_wt is None:
            raise RejectedInputError('command before any torso pose')
        R = T_wt[:3, :3].T  # world -> torso axes
        lin, ang = msg.twist.linear, msg.twist.angular
        v = R @ np.array([lin.x, lin.y, lin.z])
        if self.solver.config.full_pose:
            v = np.concatenate([v, R @ np.array([ang.x, ang.y, ang.z])])
        result = self.solver.solve(q, v, self.dt)
        self._pub_status.publish(Int8(data=int(result.status)))
        if result.status != self._last_status:
            log = (
                self.get_logger().info
                if result.status == IKStatus.NO_WARNING
                else self.get_logger().warning
            )
            log(
                f'IK status {result.status.name} (condition number '
                f'{result.condition_number:.1f}, limit scale {result.scale:.3f})',
                throttle_duration_sec=1.0,
            )
            self._last_status = result.status
        return result.qdot

    # ------------------------------------------------------------------ outputs
    def _publish_ee_pose(self, stamp: int) -> None:
        T_wt = self._poses.get(stamp)
        q = self._states.get(stamp)
        if T_wt is None or q is None or stamp not in self._awaiting_pose:
            return  # the other half of the pair is still on its way (or this one is answered)
        self._awaiting_pose.discard(stamp)
        if len(self._awaiting_pose) > _KEEP_STAMPS:  # states whose pose never came
            self._awaiting_pose = {s for s in self._awaiting_pose if s in self._states}
        T = T_wt @ self.kin.fk(q)
        msg = PoseStamped()
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, 1_000_000_000)
        msg.header.frame_id = self.world_frame
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(v) for v in T[:3, 3])
        qx, qy, qz, qw = (float(v) for v in quaternion_from_matrix(T[:3, :3]))
        o = msg.pose.orientation
        o.x, o.y, o.z, o.w = qx, qy, qz, qw
        self._pub_pose.publish(msg)

    def _publish_command(self, qdot) -> None:
        self._pub_cmd.publish(Float64MultiArray(data=[float(v) for v in qdot]))

    def _reject(self, reason: str) -> None:
        self.rejected[reason] += 1
        self.get_logger().warning(
            f'rejected: {reason} ({sum(self.rejected.values())} rejected so far); '
            f'commanding zero velocity',
            throttle_duration_sec=1.0,
        )
        self._publish_command(np.zeros(len(self.joints)))

    def _check_timeout(self) -> None:
        if self.cmd_timeout <= 0 or self._last_cmd_arrival is None:
            return
        if time.monotonic() - self._last_cmd_arrival > self.cmd_timeout:
            self._last_cmd_arrival = None  # zero once, then quiet until the next command
            self.get_logger().warning(
                f'no command for {self.cmd_timeout} s: commanding zero velocity'
            )
            self._publish_command(np.zeros(len(self.joints)))

    @staticmethod
    def _remember(store: OrderedDict, stamp: int, value) -> None:
        store[stamp] = value
        store.move_to_end(stamp)
        while len(store) > _KEEP_STAMPS:
            store.popitem(last=False)


def main(args: list[str] | None = None) -> int:
    # Executor: FUZZYPI_EXECUTOR (fuzzypi_control.executor; default single-threaded).
    from fuzzypi_control.executor import ExecutorChoiceError, make_executor, spin

    rclpy.init(args=args)
    node = None
    try:
        executor = make_executor()
        node = IKNode()
        spin(node, executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (KinematicsError, IKConfigError, ExecutorChoiceError) as exc:  # a bad model/parameter
        rclpy.logging.get_logger('ik_node').fatal(f'cannot start: {exc}')
        return 2
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
