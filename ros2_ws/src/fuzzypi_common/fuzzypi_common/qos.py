"""QoS of the topic contract, chosen once for every node.

``CONTRACT_QOS``: every per-step topic (state, commands, controller output). Reliable, volatile:
a lockstep graph must not drop a message, and ``/arm_controller/commands`` is what a
ros2_control JointGroupVelocityController subscribes with (reliable). Keep-last 100: a reliable
keep-last writer overwrites samples a slow reader has not acknowledged yet, so its history is
the time a reader (a recorder, a monitor on a loaded machine) may fall behind without losing a
step: 100 steps = 0.4 s at 250 Hz (10 was measured too short on a loaded 2-core machine).

``LATCHED_QOS``: what a late subscriber must still get, once (each node's effective
configuration, the robot description): reliable, transient local, keep-last 1.
"""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

CONTRACT_QOS = QoSProfile(
    depth=100,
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
