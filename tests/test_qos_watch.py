"""The 250 Hz path's endpoints have no per-endpoint event handlers; QosWatch still says when a
peer's QoS cannot match (what rclpy's default handlers would have said)."""

from __future__ import annotations

import time

import pytest
import rclpy
from fuzzypi_common.qos import CONTRACT_QOS, QOS_WATCH_PERIOD
from geometry_msgs.msg import TwistStamped
from graph import NodeProcess, wait_until
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

pytestmark = pytest.mark.graph


def test_a_best_effort_command_publisher_is_named_by_the_ik_node():
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('best_effort_controller', context=context)
    try:
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
        node.create_publisher(TwistStamped, '/fuzzy_pi/cmd_vel', qos)
        # Peers whose QoS does match (the contract's, and rclpy's plain reliable default): none
        # may be named. The graph reports their durations as infinite where ours are 0.
        node.create_subscription(
            Float64MultiArray, '/arm_controller/commands', lambda m: None, CONTRACT_QOS
        )
        node.create_publisher(JointState, '/joint_states', 10)
        args = [
            '--ros-args',
            '--params-file',
            'config/robot.yaml',
            '--params-file',
            'config/ik.yaml',
        ]
        with NodeProcess('fuzzypi_control', 'ik_node', args) as ik:
            wait_until(
                lambda: 'incompatible QoS' in ik.output(),
                60,
                'ik_node to name the incompatible QoS',
            )
            line = next(ln for ln in ik.output().splitlines() if 'incompatible QoS' in ln)
            assert '/best_effort_controller' in line and "'/fuzzy_pi/cmd_vel'" in line
            assert 'Best effort publisher and reliable subscription' in line
            time.sleep(2.5 * QOS_WATCH_PERIOD)  # more looks at the graph: nothing new to say
            assert node.count_subscribers('/arm_controller/commands') == 1
            assert ik.output().count('incompatible QoS') == 1, ik.output()  # once, the bad one
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)
