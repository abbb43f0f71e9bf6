"""What ``foxglove_bridge`` does with the graph's messages, without rclpy (its core).

:class:`BridgeParameters` are its parameters; :class:`Forwarding` owns the Foxglove side: the
WebSocket server (foxglove-sdk's ``foxglove.start_server``), one channel per topic, the scene
(:mod:`fuzzypi_viz.scene`) derived from its inputs, the latched messages, the log time of every
message, and which topics are forwarded. The node (:mod:`fuzzypi_viz.bridge`) declares the
parameters, makes the subscriptions and hands each message's CDR bytes to :class:`Forwarding`.

Every channel known at start (the scene's, ``/clock``, those of ``topic_types``) is made before
the server starts: foxglove-sdk 0.30 can advertise a channel made while a client is connected
before it accepts a subscription to it (the client gets "Unknown channel ID"; 1 of 40 channels
made just after a client connected, measured once here), so those never are. A late client
still gets the latched messages (the description, the static transforms, any transient-local
topic of the graph): they are sent again when a client subscribes to them (:meth:`resend`).
With ``use_sim_time`` every message is logged at the last ``/clock`` and the server announces
that time (capability ``time``); without it, at the wall clock.
"""

from __future__ import annotations

import collections
import ipaddress
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import foxglove
from foxglove.websocket import Capability, ServerListener
from fuzzypi_bag.errors import BagError
from fuzzypi_bag.msgdefs import complete_definition
from fuzzypi_bag.topics import CLOCK_TOPIC, Declared, message_class, parse_topic_types
from fuzzypi_common.parameters import param

from fuzzypi_viz.errors import VizConfigError
from fuzzypi_viz.scene import DERIVED, Scene, definition

CLOCK_TYPE = 'rosgraph_msgs/msg/Clock'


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


class AheadTopic:
    """A ``topic_types`` entry, checked: its type, class and schema; latched or not."""

    def __init__(self, declared: Declared) -> None:
        self.msgtype, self.latched = declared
        self.message_class = message_class(declared.msgtype)
        self.schema = complete_definition(declared.msgtype)


def ahead_topics(params: BridgeParameters) -> dict[str, AheadTopic]:
    """The topics to subscribe before any publisher exists, or a VizConfigError naming them."""
    try:
        declared = parse_topic_types(list(params.topic_types))
        return {topic: AheadTopic(d) for topic, d in declared.items()}
    except BagError as exc:
        raise VizConfigError(f'topic_types: {exc}') from None


class _Subscribed(ServerListener):
    """What the server's listener saw: the topics clients subscribed to (its thread, not ours)."""

    def __init__(self) -> None:
        self.topics: collections.deque[str] = collections.deque()

    def on_subscribe(self, client: Any, channel: Any) -> None:
        self.topics.append(channel.topic)


class Forwarding:
    """The Foxglove side of the bridge (see the module docstring): make the channels known at
    start with :meth:`channel`, then :meth:`start_server`; then hand it every message."""

    def __init__(self, params: BridgeParameters, scene: Scene | None, sim_time: bool) -> None:
        self.params = params
        self.scene = scene
        self.sim_time = sim_time
        self.sim_ns = 0
        self.channels: dict[str, foxglove.Channel] = {}
        self.latched: dict[str, tuple[bytes, int]] = {}  # topic -> its last message, log time
        # Derived here: a graph topic of the same name is not forwarded beside it.
        self.skipped: set[str] = set(DERIVED) if scene is not None else set()
        self.subscribed = _Subscribed()
        self.server: Any = None
        if scene is not None:
            for topic in DERIVED.values():
                self.channel(topic.name, topic.msgtype, definition(topic.msgtype))
            for out in scene.static(0):
                self.log(out.topic, out.data, latched=True)
        if sim_time:
            self.channel(CLOCK_TOPIC, CLOCK_TYPE, definition(CLOCK_TYPE))

    def forwards(self, topic: str) -> bool:
        """Whether a graph topic is forwarded (``/clock``: only as the time, when on sim time)."""
        return (
            topic not in self.skipped
            and topic not in self.params.exclude_topics
            and topic != CLOCK_TOPIC
        )

    def skip(self, topic: str) -> None:
        self.skipped.add(topic)

    def start_server(self) -> str:
        """Start the WebSocket server; its address ``ws://host:port``."""
        p = self.params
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
        return f'ws://{p.address}:{self.server.port}'

    def channel(self, topic: str, msgtype: str, schema: str) -> foxglove.Channel:
        channel = foxglove.Channel(
            topic,
            message_encoding='cdr',
            schema=foxglove.Schema(name=msgtype, encoding='ros2msg', data=schema.encode()),
        )
        self.channels[topic] = channel
        return channel

    def _now(self) -> int:
        return self.sim_ns if self.sim_time else time.time_ns()

    def log(self, topic: str, data: bytes, *, latched: bool = False) -> None:
        now = self._now()
        self.channels[topic].log(data, log_time=now)
        if latched:
            self.latched[topic] = (data, now)

    def forwarder(self, topic: str, latched: bool) -> Callable[[bytes], None]:
        """The raw subscription callback of one forwarded topic (its channel made already)."""
        scene = self.scene if self.scene is not None and topic in self.scene.inputs else None

        def on_message(data: bytes) -> None:
            self.log(topic, data, latched=latched)
            if scene is not None:
                for out in scene.feed(topic, data):
                    self.log(out.topic, out.data)

        return on_message

    def on_clock(self, sim_ns: int, data: bytes) -> None:
        self.sim_ns = sim_ns
        self.server.broadcast_time(sim_ns)
        self.channels[CLOCK_TOPIC].log(data, log_time=sim_ns)

    def resend(self) -> None:
        """Send the latched messages again to clients that subscribed since the last look."""
        topics = set()
        while self.subscribed.topics:
            topics.add(self.subscribed.topics.popleft())
        for topic in topics & self.latched.keys():
            data, log_time = self.latched[topic]
            self.channels[topic].log(data, log_time=log_time)

    def stop(self) -> None:
        if self.server is not None:
            self.server.stop()
