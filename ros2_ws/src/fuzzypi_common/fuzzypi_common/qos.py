"""QoS of the topic contract, chosen once for every node.

``CONTRACT_QOS``: every per-step topic (state, commands, controller output). Reliable keep-last 10,
volatile: a lockstep graph must not drop a message, and ``/arm_controller/commands`` is what a
ros2_control JointGroupVelocityController subscribes with (reliable).

``LATCHED_QOS``: what a late subscriber must still get, once (each node's effective
configuration, the robot description): reliable, transient local, keep-last 1.
"""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

CONTRACT_QOS = QoSProfile(
    depth=10,
    history=HistoryPolicy.KEEP_LAST,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

LATCHED_QOS = QoSProfile(
    depth=1,
    history=HistoryPolicy.KEEP_LAST,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
