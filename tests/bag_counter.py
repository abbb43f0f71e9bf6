"""The benchmark's peer: a plain rclpy process that counts raw messages of topics, nothing else.

    python tests/bag_counter.py /joint_states [/other ...]

Subscribes like bag_record (serialized, reliable, keep_last 1000) once the topic has a
publisher, and on SIGINT/SIGTERM prints ``{"topic": count, ...}`` as JSON and exits 0.
"""

from __future__ import annotations

import json
import signal
import sys

import rclpy
from fuzzypi_bag.topics import message_class
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions


def main(argv: list[str] | None = None) -> int:
    topics = (argv if argv is not None else sys.argv)[1:]
    stop: list[bool] = []
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    signal.signal(signal.SIGINT, lambda *_: stop.append(True))
    signal.signal(signal.SIGTERM, lambda *_: stop.append(True))
    node = Node('bag_counter')
    counts = dict.fromkeys(topics, 0)
    subs = {}
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)

    def counter(topic):
        def cb(_data: bytes) -> None:
            counts[topic] += 1

        return cb

    def discover() -> None:
        for topic, types in node.get_topic_names_and_types():
            if topic in counts and topic not in subs:
                cls = message_class(types[0])
                subs[topic] = node.create_subscription(cls, topic, counter(topic), qos, raw=True)
                print(f'counting {topic}', file=sys.stderr, flush=True)

    node.create_timer(0.2, discover)
    executor = SingleThreadedExecutor()  # spun exactly as bag_record spins
    executor.add_node(node)
    while not stop:
        executor.spin_once(timeout_sec=0.1)
    print(json.dumps(counts), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
