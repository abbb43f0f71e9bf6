"""bag_play: publish a bag's serialized messages with their original timing.

    bag_play BAG [--ros-args -p rate:=2.0 -p topics:="['/a']" -r /a:=/b ...]

Parameters (see config/bag.yaml): ``bag`` (or the first plain argument), ``rate`` (time
factor, 2.0 = twice as fast), ``start_offset`` [s into the bag], ``topics`` (empty: all),
``loop``, ``publish_clock`` (publish ``/clock`` = the bag time of each message before it, and
skip a recorded /clock), ``wait_for_subscribers`` and ``discovery_settle`` (start when every
publisher has that many subscriptions and none has come for that long, at most ``wait_timeout``
s, so a recorder started beside the player misses nothing), ``queue_depth`` (publisher
history, at least).
Remap topics with ROS remapping (``-r from:=to``). Each publisher takes the reliability and
durability recorded for its topic, and a depth of at least ``queue_depth``.
Refuses foreign, damaged and unindexed files, and a bag (or a topic asked for by name) whose
type is not installed here: one-line error, exit code 1; other topics of uninstalled types
(``/tf``: no tf2_msgs wheel here) are left out with a warning.
"""

from __future__ import annotations

import queue
import signal
import sys
import threading
import time
from collections.abc import Iterator

import rclpy
from fuzzypi_common.stamps import period_ns, seconds, set_stamp
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import remove_ros_args
from rosgraph_msgs.msg import Clock

from .errors import BagError, ConfigError, DefinitionError, UnknownTypeError
from .qos import publisher_qos
from .reader import BagReader
from .topics import CLOCK_TOPIC, message_class

SPIN_S = 0.0003  # busy-wait this close to a deadline: time.sleep overshoots ~0.1 ms
READ_AHEAD = 2000  # messages read ahead of the clock by a thread (a chunk takes up to ~8 ms)


def read_ahead(messages: Iterator, stop: list[bool]) -> Iterator:
    """Iterate ``messages`` from a thread, so loading a chunk never delays a due message."""
    q: queue.Queue = queue.Queue(maxsize=READ_AHEAD)
    end = object()

    def fill() -> None:
        try:
            for item in messages:
                while not stop:
                    try:
                        q.put(item, timeout=0.1)
                        break
                    except queue.Full:
                        continue
                if stop:
                    return
            q.put(end)
        except BagError as exc:  # handed to the playing thread
            q.put(exc)

    thread = threading.Thread(target=fill, name='bag_read_ahead', daemon=True)
    thread.start()
    while True:
        item = q.get()
        if item is end:
            return
        if isinstance(item, BagError):
            raise item
        yield item


def sleep_until(target: float, stop: list[bool]) -> None:
    """Sleep until ``time.monotonic() >= target`` (or a stop is asked for)."""
    while not stop:
        left = target - time.monotonic()
        if left <= 0:
            return
        if left > SPIN_S:
            time.sleep(min(left - SPIN_S, 0.1))


class Player(Node):
    """Opens the bag, creates one publisher per played topic, then :meth:`play` does the rest."""

    def __init__(self, bag_arg: str | None) -> None:
        super().__init__('bag_play')
        path = self.declare_parameter('bag', '').value or bag_arg
        self.rate = self.declare_parameter('rate', 1.0).value
        self.offset = self.declare_parameter('start_offset', 0.0).value
        wanted = self.declare_parameter('topics', Parameter.Type.STRING_ARRAY).value or []
        self.loop = self.declare_parameter('loop', False).value
        self.publish_clock = self.declare_parameter('publish_clock', False).value
        self.wait_subs = self.declare_parameter('wait_for_subscribers', 0).value
        self.wait_timeout = self.declare_parameter('wait_timeout', 10.0).value
        self.settle = self.declare_parameter('discovery_settle', 3.0).value
        depth = self.declare_parameter('queue_depth', 100).value
        if not path:
            raise ConfigError('no bag given (argument or parameter bag).')
        if not self.rate > 0:
            raise ConfigError(f'rate must be positive, not {self.rate}.')
        if self.offset < 0:
            raise ConfigError(f'start_offset must not be negative, not {self.offset}.')
        self.bag = BagReader(path)
        missing = [t for t in wanted if t not in self.bag.topics]
        if missing:
            raise ConfigError(f'{path}: no topic(s) {missing} in the bag.')
        names = wanted or sorted(self.bag.topics)
        if self.publish_clock:
            names = [t for t in names if t != CLOCK_TOPIC]
        self.pubs = {}
        self.skipped: dict[str, str] = {}  # topic -> type not installed here
        for topic in names:
            info = self.bag.topics[topic]
            try:
                cls = message_class(info.msgtype)
            except DefinitionError as exc:
                if wanted:  # asked for by name: say so and stop
                    raise UnknownTypeError(
                        f'{path}: topic {topic} has type {info.msgtype!r}, which is not '
                        'installed here; cannot publish it (select other topics with '
                        '-p topics:=...).'
                    ) from exc
                self.skipped[topic] = info.msgtype
                continue
            qos = publisher_qos(info.qos_profiles, default_depth=depth)
            self.pubs[topic] = self.create_publisher(cls, topic, qos)
        if self.skipped and not self.pubs:
            raise UnknownTypeError(
                f'{path}: no topic of an installed type; not installed here: '
                + ', '.join(f'{t} [{m}]' for t, m in self.skipped.items())
            )
        if self.skipped:  # e.g. /tf: tf2_msgs has no wheel, the bag holds it for viewers
            self.get_logger().warn(
                'not replaying (type not installed here): '
                + ', '.join(
                    f'{t} [{m}] ({self.bag.topics[t].count})' for t, m in self.skipped.items()
                )
            )
        self.played = [t for t in names if t in self.pubs]
        self.clock_pub = None
        if self.publish_clock:
            qos = QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE)
            self.clock_pub = self.create_publisher(Clock, CLOCK_TOPIC, qos)
        self.published = dict.fromkeys(self.played, 0)

    def wait_for_subscribers(self, stop: list[bool]) -> None:
        """Start once the subscribers that are coming have matched, at most ``wait_timeout`` s:
        every publisher has at least ``wait_for_subscribers`` subscriptions and as many as the
        graph shows for its topic, and no count has changed for ``discovery_settle`` s (a
        recorder of every topic subscribes only once it has seen our publishers). Reliable DDS
        sends nothing to a reader that matches after the publish."""
        pubs = dict(self.pubs)
        if self.clock_pub is not None:
            pubs[CLOCK_TOPIC] = self.clock_pub
        start = time.monotonic()
        seen: list[tuple[int, int]] = []
        changed = start
        while not stop and time.monotonic() - start < self.wait_timeout:
            now = time.monotonic()
            counts = [
                (p.get_subscription_count(), self.count_subscribers(t)) for t, p in pubs.items()
            ]
            nodes = len(self.get_node_names())  # a node appearing: its subscriptions may follow
            if [*counts, (nodes, 0)] != seen:
                seen, changed = [*counts, (nodes, 0)], now
            matched = all(m >= max(self.wait_subs, g) for m, g in counts)
            if matched and now - changed >= self.settle:
                self.get_logger().info(
                    f'{sum(m for m, _ in counts)} subscription(s) matched on {len(pubs)} '
                    f'topic(s) after {now - start:.1f} s'
                )
                return
            time.sleep(0.02)
        self.get_logger().warn(
            f'starting after {self.wait_timeout} s without {self.wait_subs} subscriber(s) on '
            f'every topic, or while subscriptions were still arriving'
        )

    def play_once(self, stop: list[bool]) -> None:
        start_ns = self.bag.start_ns + period_ns(self.offset)
        clock_ns = -1
        t0 = None
        for m in read_ahead(self.bag.raw(self.played, start_ns=start_ns), stop):
            if stop:
                return
            if t0 is None:
                t0 = time.monotonic() - seconds(m.log_time - start_ns) / self.rate
            sleep_until(t0 + seconds(m.log_time - start_ns) / self.rate, stop)
            if self.clock_pub is not None and m.log_time > clock_ns:
                clock_ns = m.log_time
                msg = Clock()
                set_stamp(msg.clock, clock_ns)
                self.clock_pub.publish(msg)
            self.pubs[m.topic].publish(m.data)
            self.published[m.topic] += 1

    def play(self, stop: list[bool]) -> None:
        self.wait_for_subscribers(stop)
        self.get_logger().info(
            f'playing {self.bag.mcap_path.name}: {len(self.played)} topics, rate {self.rate}'
            f'{", loop" if self.loop else ""}{", /clock from bag time" if self.clock_pub else ""}'
        )
        t0 = time.monotonic()
        while not stop:
            self.play_once(stop)
            if not self.loop:
                break
        wall = time.monotonic() - t0
        for pub in self.pubs.values():
            pub.wait_for_all_acked(Duration(seconds=2.0))
        total = sum(self.published.values())
        self.get_logger().info(
            f'published {total} messages in {wall:.3f} s ({total / max(wall, 1e-9):.0f} msg/s): '
            + ', '.join(f'{t}={n}' for t, n in sorted(self.published.items()))
        )


def main(args: list[str] | None = None) -> int:
    stop: list[bool] = []
    # Hand the GIL to the playing thread within 0.2 ms when the read-ahead thread holds it.
    sys.setswitchinterval(0.0002)
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    signal.signal(signal.SIGINT, lambda *_: stop.append(True))
    signal.signal(signal.SIGTERM, lambda *_: stop.append(True))
    plain = remove_ros_args(args if args is not None else sys.argv)[1:]
    node = None
    code = 0
    try:
        node = Player(plain[0] if plain else None)
        node.play(stop)
    except BagError as exc:
        print(f'bag_play: error: {exc}', file=sys.stderr)
        code = 1
    finally:
        if node is not None:
            node.bag.close()
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == '__main__':
    sys.exit(main())
