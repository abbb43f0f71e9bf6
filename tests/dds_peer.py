"""One side of the two-process DDS test: ``pub`` or ``sub`` of fuzzypi_msgs/FuzzyPIState.

python tests/dds_peer.py pub N   publishes N numbered states once a subscriber matched
python tests/dds_peer.py sub N   prints each received state as one JSON line, exits after N
"""

from __future__ import annotations

import json
import sys
import time

import rclpy
from fuzzypi_msgs.msg import FuzzyPIAxis, FuzzyPIState
from rclpy.qos import QoSProfile, ReliabilityPolicy

TOPIC = '/fuzzy_pi/state'
QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)


def make_state(i: int) -> FuzzyPIState:
    msg = FuzzyPIState()
    msg.header.stamp.sec = i
    msg.header.stamp.nanosec = 4_000_000
    msg.header.frame_id = 'world'
    msg.mode = FuzzyPIState.MODE_FUZZY_PI
    msg.set_names = ['NL', 'NS', 'ZO', 'PS', 'PL']
    for k, name in enumerate('xyz'):
        axis = FuzzyPIAxis(name=name, error=0.01 * i + k, kp=1.0 + 0.1 * k, ki=0.5)
        axis.rule_strength[i % 25] = 1.0
        msg.axes[k] = axis
    msg.rejected_inputs = i
    return msg


def summary(msg: FuzzyPIState) -> dict:
    return {
        'sec': msg.header.stamp.sec,
        'mode': msg.mode,
        'sets': list(msg.set_names),
        'axes': [[a.name, a.error, a.kp, a.ki, int(a.rule_strength.argmax())] for a in msg.axes],
        'rejected': msg.rejected_inputs,
    }


def main() -> int:
    role, count = sys.argv[1], int(sys.argv[2])
    rclpy.init()
    node = rclpy.create_node(f'dds_peer_{role}')
    try:
        if role == 'pub':
            pub = node.create_publisher(FuzzyPIState, TOPIC, QOS)
            deadline = time.monotonic() + 30.0
            while pub.get_subscription_count() == 0:
                if time.monotonic() > deadline:
                    print('no subscriber matched within 30 s', file=sys.stderr)
                    return 1
                rclpy.spin_once(node, timeout_sec=0.05)
            for i in range(count):
                pub.publish(make_state(i))
            # Reliable delivery finishes in the background; give it time before the writer dies.
            end = time.monotonic() + 10.0
            while time.monotonic() < end and pub.get_subscription_count() > 0:
                rclpy.spin_once(node, timeout_sec=0.05)
        else:
            received = []
            node.create_subscription(FuzzyPIState, TOPIC, received.append, QOS)
            deadline = time.monotonic() + 30.0
            while len(received) < count and time.monotonic() < deadline:
                rclpy.spin_once(node, timeout_sec=0.05)
            for msg in received:
                print(json.dumps(summary(msg)), flush=True)
            return 0 if len(received) == count else 1
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
