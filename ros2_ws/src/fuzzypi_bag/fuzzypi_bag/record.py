"""bag_record: record topics to a rosbag2 MCAP bag with serialized (raw) subscriptions.

Parameters (see config/bag.yaml): ``output`` (bag folder, must not exist; default
``rosbag2_<UTC time>`` in the working directory), ``topics`` (record these; empty: every topic
discovered, including ones that appear later), ``topic_types`` (``/topic:pkg/msg/Type``
entries subscribed at start if selected, before any publisher exists, so a graph started at
once loses no first steps; reliable/volatile), ``exclude_topics``, ``compression`` (``none`` |
``zstd``), ``chunk_size`` [bytes], ``flush_period`` [s], ``discovery_period`` [s],
``queue_depth`` and the standard ``use_sim_time``. ``scene`` (false): also write the topics
Foxglove draws (``/tf``, ``/tf_static``, ``/robot_description``, markers), derived from the
recorded state by :mod:`fuzzypi_viz.recording`, whose parameters it then declares.

Timestamps: publish time = the publisher's source timestamp; log time = receive time, taken from
the last ``/clock`` this recorder received when ``use_sim_time`` is true (nothing is stored before
the first ``/clock``; ``/clock`` itself is recorded), else the DDS receive timestamp.
SIGINT/SIGTERM: stop, take what DDS already delivered, finalise the bag and metadata.yaml, log
the stored count per topic (also in metadata.yaml, and ``custom_data`` holds the drop counts).
"""

from __future__ import annotations

import signal
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

import rclpy
from fuzzypi_common.qos import NO_SUBSCRIPTION_EVENTS, QosWatch
from fuzzypi_common.stamps import to_ns
from rclpy.clock import Clock, ClockType
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock as ClockMsg

from .errors import BagError, ConfigError, DefinitionError
from .msgdefs import complete_definition
from .qos import profile_to_map, subscription_qos
from .storage import BagWriter, WriterOptions
from .topics import CLOCK_TOPIC, is_hidden, message_class, parse_topic_types


class Recorder(Node):
    """Subscribes raw to the selected topics and writes every message to a BagWriter."""

    def __init__(self) -> None:
        super().__init__('bag_record')
        stamp = datetime.now(timezone.utc).strftime('%Y_%m_%d-%H_%M_%S')
        output = self.declare_parameter('output', '').value or f'rosbag2_{stamp}'
        self.topics_wanted = list(
            self.declare_parameter('topics', Parameter.Type.STRING_ARRAY).value or []
        )
        self.exclude = set(
            self.declare_parameter('exclude_topics', ['/rosout', '/parameter_events']).value
        )
        options = WriterOptions(
            compression=self.declare_parameter('compression', 'none').value,
            chunk_size=self.declare_parameter('chunk_size', 256 * 1024).value,
        )
        flush_period = self.declare_parameter('flush_period', 1.0).value
        discovery_period = self.declare_parameter('discovery_period', 0.5).value
        self.depth = self.declare_parameter('queue_depth', 1000).value
        if flush_period <= 0 or discovery_period <= 0 or self.depth < 1:
            raise ConfigError('flush_period, discovery_period and queue_depth must be positive.')
        declared = self.declare_parameter('topic_types', Parameter.Type.STRING_ARRAY).value
        self.declared = parse_topic_types(declared or [])
        for msgtype, _ in self.declared.values():  # refuse uninstalled types before the bag exists
            message_class(msgtype)
            complete_definition(msgtype)
        self.sim_time = self.get_parameter('use_sim_time').value
        if self.sim_time and self.topics_wanted and CLOCK_TOPIC not in self.topics_wanted:
            self.topics_wanted.append(CLOCK_TOPIC)
        self.scene = None
        if self.declare_parameter('scene', False).value:
            from fuzzypi_viz.recording import SceneRecording  # only for a recorder that asks

            self.scene = SceneRecording(self)

        self.writer = BagWriter(Path(output), options)
        self.sim_ns: int | None = None
        self.dropped_before_clock: dict[str, int] = {}
        self.held_for_clock: list[tuple[int, int, bytes]] = []  # latched, before any /clock
        self.first_sequence: dict[str, int | None] = {}  # publication sequence of the first
        self.missed_before_subscription: dict[str, int] = {}
        self.skipped: set[str] = set()
        self.subs: dict[str, object] = {}
        self.received = 0
        self.clock_channel: int | None = None
        if self.sim_time:
            # Created first, so in every executor cycle /clock is taken before the data it
            # stamps. Best effort like rclpy's own time source, so any /clock publisher matches;
            # reliable when topic_types declares /clock (our drivers publish it reliable), so a
            # busy moment loses none of the recorded clock.
            reliability = (
                ReliabilityPolicy.RELIABLE
                if CLOCK_TOPIC in self.declared
                else ReliabilityPolicy.BEST_EFFORT
            )
            qos = QoSProfile(depth=self.depth, reliability=reliability)
            self.subs[CLOCK_TOPIC] = self.create_subscription(
                ClockMsg,
                CLOCK_TOPIC,
                self._on_clock,
                qos,
                raw=True,
                event_callbacks=NO_SUBSCRIPTION_EVENTS,
            )
        for topic, (msgtype, latched) in self.declared.items():
            if self._selected(topic) and not (topic == CLOCK_TOPIC and self.sim_time):
                self._presubscribe(topic, msgtype, latched)  # (/clock: subscribed above)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(discovery_period, self.discover, clock=steady)
        self.create_timer(flush_period, self.writer.flush, clock=steady)
        self.qos_watch = QosWatch(self)
        self.get_logger().info(
            f'recording to {self.writer.folder} '
            f'({"topics " + " ".join(self.topics_wanted) if self.topics_wanted else "all topics"}'
            f', {options.compression}, chunk {options.chunk_size} B'
            f'{", sim time" if self.sim_time else ""})'
        )
        self.discover()

    def _selected(self, topic: str) -> bool:
        if self.topics_wanted:
            return topic in self.topics_wanted
        return topic not in self.exclude and not is_hidden(topic)

    def discover(self) -> None:
        """Subscribe to every selected topic that has a publisher and is not recorded yet."""
        for topic, types in self.get_topic_names_and_types():
            if topic in self.subs or topic in self.skipped or not self._selected(topic):
                continue
            if len(types) != 1:
                self.get_logger().warn(f'not recording {topic}: several types {types}')
                self.skipped.add(topic)
                continue
            if not self.get_publishers_info_by_topic(topic):
                continue  # wait for a publisher: its QoS decides ours
            try:
                self._subscribe(topic, types[0])
            except DefinitionError as exc:
                self.get_logger().error(f'not recording {topic}: {exc}')
                self.skipped.add(topic)

    def _register(self, topic: str, msgtype: str) -> tuple[int, list]:
        """Add the topic to the bag with its publishers' QoS and type hash; (channel, QoS)."""
        infos = self.get_publishers_info_by_topic(topic)
        offered = [i.qos_profile for i in infos]
        channel = self.writer.add_topic(
            topic,
            msgtype,
            complete_definition(msgtype),
            str(infos[0].topic_type_hash) if infos else '',
            [profile_to_map(q) for q in offered],
        )
        return channel, offered

    def _presubscribe(self, topic: str, msgtype: str, latched: bool) -> None:
        """Subscribe before any publisher exists (reliable; volatile as the graph's state, or
        transient local for a latched topic); the topic enters the bag, with its publishers'
        QoS, at its first message."""
        cls = message_class(msgtype)
        durability = DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE
        qos = QoSProfile(
            depth=self.depth, reliability=ReliabilityPolicy.RELIABLE, durability=durability
        )
        callback = self._callback(topic, None, msgtype, latched)
        self.subs[topic] = self.create_subscription(
            cls, topic, callback, qos, raw=True, event_callbacks=NO_SUBSCRIPTION_EVENTS
        )
        self.get_logger().info(
            f'subscribed ahead to {topic} [{msgtype}] reliable/{durability.name.lower()}'
        )

    def _subscribe(self, topic: str, msgtype: str) -> None:
        cls = message_class(msgtype)
        channel, offered = self._register(topic, msgtype)
        qos = subscription_qos(offered, self.depth)
        latched = qos.durability == DurabilityPolicy.TRANSIENT_LOCAL
        callback = self._callback(topic, channel, msgtype, latched)
        self.subs[topic] = self.create_subscription(
            cls, topic, callback, qos, raw=True, event_callbacks=NO_SUBSCRIPTION_EVENTS
        )
        self.get_logger().info(
            f'recording {topic} [{msgtype}] {qos.reliability.name.lower()}/'
            f'{qos.durability.name.lower()} ({len(offered)} publisher(s))'
        )

    def _on_clock(self, data: bytes, info: dict) -> None:
        """The recorder's sim clock (and, if selected, the recorded /clock topic)."""
        self.sim_ns = to_ns(deserialize_message(data, ClockMsg).clock)
        self.received += 1
        self._release_held(self.sim_ns)
        if self.clock_channel is None:
            if not self._selected(CLOCK_TOPIC):
                return
            self.clock_channel, _ = self._register(CLOCK_TOPIC, 'rosgraph_msgs/msg/Clock')
            self.get_logger().info(f'recording {CLOCK_TOPIC} [rosgraph_msgs/msg/Clock]')
        self.writer.write(self.clock_channel, self.sim_ns, info['source_timestamp'], data)

    def _callback(self, topic: str, channel: int | None, msgtype: str, latched: bool = False):
        writer = self.writer
        sim_time = self.sim_time
        scene = self.scene
        channels = [channel]

        def on_message(data: bytes, info: dict) -> None:
            self.received += 1
            if channels[0] is None:  # subscribed ahead: registered at the first message
                channels[0], _ = self._register(topic, msgtype)
                self.get_logger().info(f'recording {topic} [{msgtype}] (subscribed ahead)')
            if topic not in self.first_sequence:
                self._first_message(topic, info, latched)
            if sim_time:
                if self.sim_ns is None and latched:
                    # A latched message (sent once, at start) is kept for the first /clock.
                    self.held_for_clock.append((channels[0], info['source_timestamp'], data))
                    return
                if self.sim_ns is None:
                    self.dropped_before_clock[topic] = self.dropped_before_clock.get(topic, 0) + 1
                    self.get_logger().warn(
                        'no /clock yet: not storing messages', throttle_duration_sec=2.0
                    )
                    return
                log_time = self.sim_ns
            else:
                log_time = info['received_timestamp']
            writer.write(channels[0], log_time, info['source_timestamp'], data)
            if scene is not None and topic in scene.inputs:
                scene.feed(writer, topic, log_time, data)

        return on_message

    def _first_message(self, topic: str, info: dict, latched: bool) -> None:
        """A topic whose first message reaching us is not its publisher's first started before
        we subscribed: say how many messages the bag lacks (a latched topic resends its last)."""
        sequence = info.get('publication_sequence_number')
        self.first_sequence[topic] = sequence
        if latched or not isinstance(sequence, int) or sequence <= 1:
            return
        self.missed_before_subscription[topic] = sequence - 1
        self.get_logger().warn(
            f'{topic} started before the recorder subscribed: its first {sequence - 1} '
            f'message(s) are not in the bag'
        )

    def _release_held(self, log_time: int | None) -> None:
        """Write the latched messages held for the first /clock (``None``: their publish time)."""
        for channel, publish_time, data in self.held_for_clock:
            self.writer.write(
                channel, publish_time if log_time is None else log_time, publish_time, data
            )
        self.held_for_clock.clear()

    def finish(self) -> dict:
        """Close the bag; log and return per-topic stored counts."""
        self._release_held(None)  # no /clock ever came: nothing latched is lost
        counts = self.writer.counts()
        for topic, n in sorted(self.dropped_before_clock.items()):
            self.writer.custom_data[f'dropped_before_clock:{topic}'] = str(n)
        for topic, n in sorted(self.missed_before_subscription.items()):
            self.writer.custom_data[f'missed_before_subscription:{topic}'] = str(n)
        self.writer.custom_data['recorder'] = 'fuzzypi_bag/bag_record'
        self.writer.close()
        total = sum(counts.values())
        for topic, n in sorted(counts.items()):
            self.get_logger().info(f'stored {topic}: {n}')
        dropped = sum(self.dropped_before_clock.values())
        missed = sum(self.missed_before_subscription.values())
        self.get_logger().info(
            f'bag closed: {self.writer.folder} stored {total} messages'
            f' on {len(counts)} topics, {dropped} dropped before the first /clock,'
            f' {missed} published before the recorder subscribed'
        )
        return counts


DRAIN_LIMIT = 10.0  # s: at most this long to take what DDS delivered before a stop


def run(executor: SingleThreadedExecutor, node: Recorder, stop: list[bool]) -> None:
    """Spin until a stop is asked for, then take what DDS has already delivered (a backlog
    after a fast replay takes seconds), until nothing arrives for 3 spins or DRAIN_LIMIT."""
    while not stop:
        executor.spin_once(timeout_sec=0.1)
    deadline = time.monotonic() + DRAIN_LIMIT
    quiet = 0
    while quiet < 3 and time.monotonic() < deadline:
        before = node.received
        executor.spin_once(timeout_sec=0.02)
        quiet = quiet + 1 if node.received == before else 0


def main(args: list[str] | None = None) -> int:
    stop: list[bool] = []

    def on_signal(signum: int, _frame: object) -> None:
        stop.append(True)

    # Our own handlers for both signals (rclpy's would shut the context before we drain).
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    node = None
    code = 0
    try:
        node = Recorder()
        # Single-threaded: rclpy 7.1's EventsExecutor cannot call _on_clock, which takes the
        # message info (measured by benchmarks/bench_graph.py).
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        run(executor, node, stop)
        node.finish()
    except BagError as exc:
        print(f'bag_record: error: {exc}', file=sys.stderr)
        code = 2
    finally:
        if node is not None:
            if not node.writer.closed:
                node.finish()  # an unexpected error: still leave a finalised bag behind
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == '__main__':
    sys.exit(main())
