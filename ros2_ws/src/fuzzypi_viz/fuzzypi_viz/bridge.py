"""foxglove_bridge: the live graph over the Foxglove WebSocket protocol (a small foxglove_bridge).

    scripts/run_node.sh fuzzypi_viz foxglove_bridge --ros-args --params-file config/robot.yaml \\
        --params-file config/sim.yaml --params-file config/foxglove.yaml
    # Foxglove: Open connection > Foxglove WebSocket > ws://127.0.0.1:8765

Every topic of the graph is forwarded as it arrives, its CDR bytes untouched (encoding ``cdr``,
schema ``ros2msg``: what foxglove_bridge serves), and the scene (:mod:`fuzzypi_viz.scene`) adds
``/tf``, ``/tf_static``, ``/robot_description`` and the ``/viz/...`` markers, computed in this
process from ``/joint_states``, ``/torso/pose``, ``/ee/pose`` and ``/ee/target`` exactly as the
recorder computes them for a bag. So ``config/foxglove_layout.json`` shows the same panels live
as on a recorded run. Channels, server, scene, latched messages and time:
:mod:`fuzzypi_viz.bridge_core`, the ROS-free core this node hands every message to.

Parameters (``config/foxglove.yaml``, :class:`~fuzzypi_viz.bridge_core.BridgeParameters`):
``address`` (127.0.0.1 by default: loopback, only this machine can connect), ``port`` (0: any
free one, logged), ``exclude_topics``, ``discovery_period`` [s], ``queue_depth``, ``scene``; with
``scene`` also ``RobotParameters`` (``config/robot.yaml``) and ``SceneParameters``
(``config/sim.yaml``'s payload, ``config/foxglove.yaml``); ``use_sim_time``. Topics whose type is
not installed here are skipped (logged once); those of ``topic_types`` (the scene's inputs and
what the layout plots) are subscribed before the server starts.

Exit code 2 for a configuration it cannot use (a parameter, an address or port it cannot listen
on), 0 on Ctrl-C.
"""

from __future__ import annotations

from typing import Any

from fuzzypi_bag.errors import DefinitionError
from fuzzypi_bag.msgdefs import complete_definition
from fuzzypi_bag.qos import subscription_qos
from fuzzypi_bag.topics import CLOCK_TOPIC, is_hidden, message_class
from fuzzypi_common.parameters import RobotParameters, declare, parse
from fuzzypi_common.stamps import to_ns
from fuzzypi_control.executor import run_node
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock as ClockMsg

from fuzzypi_viz.bridge_core import BridgeParameters, Forwarding, ahead_topics, is_loopback
from fuzzypi_viz.errors import VizConfigError
from fuzzypi_viz.scene import Scene, SceneParameters

NAME = 'foxglove_bridge'
RESEND_PERIOD = 0.1  # s between two looks at the clients that subscribed to a latched topic


class BridgeNode(Node):
    """Forwards the graph to a Foxglove WebSocket server, with the scene derived live."""

    def __init__(self) -> None:
        super().__init__(NAME)
        self.params = p = parse(BridgeParameters, declare(self, BridgeParameters), VizConfigError)
        sim_time = bool(self.get_parameter('use_sim_time').value)
        scene = None
        if p.scene:
            values = {**declare(self, RobotParameters), **declare(self, SceneParameters)}
            scene = Scene.from_values(values)
        self.forwarding = Forwarding(p, scene, sim_time)
        self.subs: dict[str, Any] = {}
        if sim_time:
            # Best effort, like rclpy's own time source: any /clock publisher matches.
            qos = QoSProfile(depth=p.queue_depth, reliability=ReliabilityPolicy.BEST_EFFORT)
            self.subs[CLOCK_TOPIC] = self.create_subscription(
                ClockMsg, CLOCK_TOPIC, self._on_clock, qos, raw=True
            )
        self._subscribe_ahead()
        where = self.forwarding.start_server()
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(p.discovery_period, self.discover, clock=steady)
        self.create_timer(RESEND_PERIOD, self.forwarding.resend, clock=steady)
        warning = '' if is_loopback(p.address) else ' (NOT loopback: reachable from that network)'
        self.get_logger().info(
            f'serving {where}{warning}; Foxglove: Open connection > Foxglove WebSocket > {where}'
            f'{", scene derived" if scene else ""}{", sim time" if sim_time else ""}'
        )
        self.discover()

    def _subscribe_ahead(self) -> None:
        """``topic_types``: subscribed before any publisher exists (reliable; transient local for
        a latched topic), so the view shows the first step."""
        for topic, ahead in ahead_topics(self.params).items():
            if not self.forwarding.forwards(topic):
                continue
            durability = (
                DurabilityPolicy.TRANSIENT_LOCAL if ahead.latched else DurabilityPolicy.VOLATILE
            )
            qos = QoSProfile(
                depth=self.params.queue_depth,
                reliability=ReliabilityPolicy.RELIABLE,
                durability=durability,
            )
            self.forwarding.channel(topic, ahead.msgtype, ahead.schema)
            callback = self.forwarding.forwarder(topic, ahead.latched)
            self.subs[topic] = self.create_subscription(
                ahead.message_class, topic, callback, qos, raw=True
            )

    def discover(self) -> None:
        """Subscribe to every topic with a publisher that is not forwarded yet."""
        for topic, types in self.get_topic_names_and_types():
            if topic in self.subs or not self.forwarding.forwards(topic) or is_hidden(topic):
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
            self.forwarding.channel(topic, types[0], schema)
            callback = self.forwarding.forwarder(topic, latched)
            self.subs[topic] = self.create_subscription(cls, topic, callback, qos, raw=True)
            self.get_logger().info(f'forwarding {topic} [{types[0]}]')

    def _skip(self, topic: str, why: str) -> None:
        self.forwarding.skip(topic)
        self.get_logger().warn(f'not forwarding {topic}: {why}')

    def _on_clock(self, data: bytes) -> None:
        self.forwarding.on_clock(to_ns(deserialize_message(data, ClockMsg).clock), data)

    def destroy_node(self) -> None:
        self.forwarding.stop()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    return run_node(BridgeNode, NAME, args)


if __name__ == '__main__':
    import sys

    sys.exit(main())
