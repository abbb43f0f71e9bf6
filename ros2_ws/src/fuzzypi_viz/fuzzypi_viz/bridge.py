"""foxglove_bridge: the live graph over the Foxglove WebSocket protocol (a small foxglove_bridge).

    scripts/run_node.sh fuzzypi_viz foxglove_bridge --ros-args --params-file config/robot.yaml \\
        --params-file config/sim.yaml --params-file config/foxglove.yaml
    # Foxglove: Open connection > Foxglove WebSocket > ws://127.0.0.1:8765

Every topic of the graph is forwarded as it arrives, its CDR bytes untouched (encoding ``cdr``,
schema ``ros2msg``: what foxglove_bridge serves), and the scene (:mod:`fuzzypi_viz.scene`) adds
``/tf``, ``/tf_static``, ``/robot_description`` and the ``/viz/...`` markers, computed in this
process from ``/joint_states``, ``/torso/pose``, ``/ee/pose`` and ``/ee/target`` exactly as the
recorder computes them for a bag. So ``config/foxglove_layout.json`` shows the same panels live
as on a recorded run. The server is foxglove-sdk's (``foxglove.start_server``).

Parameters (``config/foxglove.yaml``, :class:`BridgeParameters`): ``address`` (127.0.0.1 by
default: loopback, only this machine can connect), ``port`` (0: any free one, logged),
``exclude_topics``, ``discovery_period`` [s], ``queue_depth``, ``scene``; with ``scene`` also
``RobotParameters`` (``config/robot.yaml``) and ``SceneParameters`` (``config/sim.yaml``'s
payload, ``config/foxglove.yaml``). With ``use_sim_time`` every message is logged at the last
``/clock`` and the server announces that time (capability ``time``), so a live view and a bag
share one time axis; without it, at the wall clock.

A late client still gets the latched messages (the description, the static transforms, any
transient-local topic of the graph): they are sent again when a client subscribes to them.
Topics whose type is not installed here are skipped (logged once). The topics of
``topic_types`` (the scene's inputs and what the layout plots) are subscribed and their channels
made before the server starts: foxglove-sdk 0.30 can advertise a channel made while a client is
connected before it accepts a subscription to it (the client gets "Unknown channel ID"; 1 of 40
channels made just after a client connected, measured once here), so those never are.

Exit code 2 for a configuration it cannot use (a parameter, an address or port it cannot listen
on), 0 on Ctrl-C.
"""

from __future__ import annotations

import collections
import ipaddress
import time
from dataclasses import dataclass
from typing import Any

import foxglove
from foxglove.websocket import Capability, ServerListener
from fuzzypi_bag.errors import BagError, DefinitionError
from fuzzypi_bag.msgdefs import complete_definition
from fuzzypi_bag.qos import subscription_qos
from fuzzypi_bag.topics import CLOCK_TOPIC, is_hidden, message_class, parse_topic_types
from fuzzypi_common.parameters import RobotParameters, declare, param, parse
from fuzzypi_common.stamps import to_ns
from fuzzypi_control.executor import run_node
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock as ClockMsg

from fuzzypi_viz.errors import VizConfigError
from fuzzypi_viz.scene import DERIVED, Scene, SceneParameters, definition

NAME = 'foxglove_bridge'
RESEND_PERIOD = 0.1  # s between two looks at the clients that subscribed to a latched topic


@dataclass(frozen=True)
class BridgeParameters:
    """The bridge's own parameters (``config/foxglove.yaml``); safe defaults: loopback."""

    address: str = param('127.0.0.1', 'IP address the WebSocket server listens on (loopback)')
    port: int = param(8765, 'TCP port of the WebSocket server (0: any free port)', minimum=0)
    topic_types: tuple[str, ...] = param(
        (), 'topics forwarded from the start, as /topic:pkg/msg/Type[:transient_local]'
    )
    exclude_topics: tuple[str, ...] = param(
        ('/rosout', '/parameter_events'), 'topics never forwarded'
    )
    discovery_period: float = param(0.5, 'seconds between two looks for new topics', above=0.0)
    queue_depth: int = param(100, 'reader history per forwarded topic', minimum=1)
    scene: bool = param(True, 'derive /tf, /tf_static, /robot_description and the markers')

    def __post_init__(self) -> None:
        if self.port > 65535:
            raise ValueError(f'port: expected 0..65535, got {self.port}')
        try:
            ipaddress.ip_address(self.address)
        except ValueError:
            raise ValueError(
                f'address: expected an IP address such as 127.0.0.1, got {self.address!r}'
            ) from None


def is_loopback(address: str) -> bool:
    return ipaddress.ip_address(address).is_loopback


class _Subscribed(ServerListener):
    """What the server's listener saw: the topics clients subscribed to (its thread, not ours)."""

    def __init__(self) -> None:
        self.topics: collections.deque[str] = collections.deque()

    def on_subscribe(self, client: Any, channel: Any) -> None:
        self.topics.append(channel.topic)


class BridgeNode(Node):
    """Forwards the graph to a Foxglove WebSocket server, with the scene derived live."""

    def __init__(self) -> None:
        super().__init__(NAME)
        self.params = parse(BridgeParameters, declare(self, BridgeParameters), VizConfigError)
        self.sim_time = bool(self.get_parameter('use_sim_time').value)
        self.scene = None
        if self.params.scene:
            values = {**declare(self, RobotParameters), **declare(self, SceneParameters)}
            self.scene = Scene.from_values(values)
        self.sim_ns = 0
        self.channels: dict[str, foxglove.Channel] = {}
        self.latched: dict[str, tuple[bytes, int]] = {}  # topic -> its last message, log time
        self.subs: dict[str, Any] = {}
        # Derived here: a graph topic of the same name is not forwarded beside it.
        self.skipped: set[str] = set(DERIVED) if self.scene is not None else set()
        self.subscribed = _Subscribed()
        p = self.params
        # Every channel known now is made before the server starts (see the module docstring).
        if self.scene is not None:
            for topic in DERIVED.values():
                self._channel(topic.name, topic.msgtype, definition(topic.msgtype))
            for out in self.scene.static(0):
                self._log(out.topic, out.data, latched=True)
        if self.sim_time:
            self._channel(
                CLOCK_TOPIC, 'rosgraph_msgs/msg/Clock', definition('rosgraph_msgs/msg/Clock')
            )
            # Best effort, like rclpy's own time source: any /clock publisher matches.
            qos = QoSProfile(depth=p.queue_depth, reliability=ReliabilityPolicy.BEST_EFFORT)
            self.subs[CLOCK_TOPIC] = self.create_subscription(
                ClockMsg, CLOCK_TOPIC, self._on_clock, qos, raw=True
            )
        self._subscribe_ahead()
        try:
            self.server = foxglove.start_server(
                name='fuzzypi',
                host=p.address,
                port=p.port,
                capabilities=[Capability.Time] if self.sim_time else [],
                server_listener=self.subscribed,
            )
        except RuntimeError as exc:
            raise VizConfigError(
                f'address/port: cannot listen on {p.address}:{p.port}: {exc}'
            ) from None
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(p.discovery_period, self.discover, clock=steady)
        self.create_timer(RESEND_PERIOD, self._resend, clock=steady)
        where = f'ws://{p.address}:{self.server.port}'
        warning = '' if is_loopback(p.address) else ' (NOT loopback: reachable from that network)'
        self.get_logger().info(
            f'serving {where}{warning}; Foxglove: Open connection > Foxglove WebSocket > {where}'
            f'{", scene derived" if self.scene else ""}{", sim time" if self.sim_time else ""}'
        )
        self.discover()

    def _now(self) -> int:
        return self.sim_ns if self.sim_time else time.time_ns()

    def _channel(self, topic: str, msgtype: str, schema: str) -> foxglove.Channel:
        channel = foxglove.Channel(
            topic,
            message_encoding='cdr',
            schema=foxglove.Schema(name=msgtype, encoding='ros2msg', data=schema.encode()),
        )
        self.channels[topic] = channel
        return channel

    def _log(self, topic: str, data: bytes, *, latched: bool = False) -> None:
        now = self._now()
        self.channels[topic].log(data, log_time=now)
        if latched:
            self.latched[topic] = (data, now)

    def _subscribe_ahead(self) -> None:
        """``topic_types``: subscribed before any publisher exists (reliable; transient local for
        a latched topic), so the view shows the first step."""
        try:
            declared = parse_topic_types(list(self.params.topic_types))
            classes = {t: message_class(d.msgtype) for t, d in declared.items()}
            schemas = {t: complete_definition(d.msgtype) for t, d in declared.items()}
        except BagError as exc:
            raise VizConfigError(f'topic_types: {exc}') from None
        for topic, (msgtype, latched) in declared.items():
            if topic in self.skipped or topic in self.params.exclude_topics or topic == CLOCK_TOPIC:
                continue
            durability = DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE
            qos = QoSProfile(
                depth=self.params.queue_depth,
                reliability=ReliabilityPolicy.RELIABLE,
                durability=durability,
            )
            self._channel(topic, msgtype, schemas[topic])
            self.subs[topic] = self.create_subscription(
                classes[topic], topic, self._forward(topic, latched), qos, raw=True
            )

    def discover(self) -> None:
        """Subscribe to every topic with a publisher that is not forwarded yet."""
        for topic, types in self.get_topic_names_and_types():
            if topic in self.subs or topic in self.skipped:
                continue
            if topic in self.params.exclude_topics or is_hidden(topic) or topic == CLOCK_TOPIC:
                continue  # (/clock: its own subscription, or wall time and not forwarded)
            infos = self.get_publishers_info_by_topic(topic)
            if not infos:
                continue
            if len(types) != 1:
                self._skip(topic, f'several types {types}')
                continue
            try:
                cls = message_class(types[0])
                schema = complete_definition(types[0])
            except DefinitionError as exc:
                self._skip(topic, str(exc))
                continue
            qos = subscription_qos([i.qos_profile for i in infos], self.params.queue_depth)
            latched = qos.durability == DurabilityPolicy.TRANSIENT_LOCAL
            self._channel(topic, types[0], schema)
            self.subs[topic] = self.create_subscription(
                cls, topic, self._forward(topic, latched), qos, raw=True
            )
            self.get_logger().info(f'forwarding {topic} [{types[0]}]')

    def _skip(self, topic: str, why: str) -> None:
        self.skipped.add(topic)
        self.get_logger().warn(f'not forwarding {topic}: {why}')

    def _forward(self, topic: str, latched: bool):
        scene = self.scene if self.scene is not None and topic in self.scene.inputs else None

        def on_message(data: bytes) -> None:
            self._log(topic, data, latched=latched)
            if scene is not None:
                for out in scene.feed(topic, data):
                    self._log(out.topic, out.data)

        return on_message

    def _on_clock(self, data: bytes) -> None:
        self.sim_ns = to_ns(deserialize_message(data, ClockMsg).clock)
        self.server.broadcast_time(self.sim_ns)
        self.channels[CLOCK_TOPIC].log(data, log_time=self.sim_ns)

    def _resend(self) -> None:
        """Send the latched messages again to clients that subscribed since the last look."""
        topics = set()
        while self.subscribed.topics:
            topics.add(self.subscribed.topics.popleft())
        for topic in topics & self.latched.keys():
            data, log_time = self.latched[topic]
            self.channels[topic].log(data, log_time=log_time)

    def destroy_node(self) -> None:
        self.server.stop()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    return run_node(BridgeNode, NAME, args)


if __name__ == '__main__':
    import sys

    sys.exit(main())
