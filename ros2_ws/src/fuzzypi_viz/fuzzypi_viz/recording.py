"""The scene inside ``bag_record`` (its parameter ``scene: true``): derived topics in the bag.

The recorder hands every recorded message of the scene's inputs to :class:`SceneRecording`, which
writes what the :class:`~fuzzypi_viz.scene.Scene` derives into the same bag, with the log time of
the message that completed it: ``/tf`` of step k is logged with ``/joint_states`` of step k. The
latched ``/robot_description`` and ``/tf_static`` are written once, at the first input. So the
derived topics cost the graph nothing over DDS (they are never published) and the recorder a
fraction of a control period per step (``benchmarks`` measure it); the bag holds nothing that
its own ``/joint_states`` and ``/torso/pose`` do not determine.

Parameters, declared on the recorder only when ``scene`` is true: ``RobotParameters``
(``config/robot.yaml``) and :class:`~fuzzypi_viz.scene.SceneParameters` (``config/sim.yaml``'s
payload with the run's ``payload_mass``, ``config/foxglove.yaml``).
"""

from __future__ import annotations

from typing import Any

from fuzzypi_bag.errors import ConfigError as BagConfigError
from fuzzypi_bag.qos import profile_to_map
from fuzzypi_common.parameters import RobotParameters, declare
from fuzzypi_common.qos import CONTRACT_QOS, LATCHED_QOS

from fuzzypi_viz.errors import VizConfigError
from fuzzypi_viz.scene import DERIVED, Derived, Scene, SceneParameters, definition, type_hash


class SceneRecording:
    """A recorder's scene: declared on ``node``, written to the bag given to :meth:`feed`."""

    def __init__(self, node: Any) -> None:
        values = {**declare(node, RobotParameters), **declare(node, SceneParameters)}
        try:
            self.scene = Scene.from_values(values)
        except VizConfigError as exc:
            raise BagConfigError(f'scene: {exc}') from None
        self.inputs = self.scene.inputs
        self._channels: dict[str, int] = {}
        self._started = False

    def feed(self, writer: Any, topic: str, log_time: int, data: bytes) -> None:
        """One recorded message of an input topic: write what it completes to ``writer``."""
        if not self._started:
            self._started = True
            for out in self.scene.static(log_time):
                self._write(writer, out, log_time)
        rejected = sum(self.scene.rejected.values())
        for out in self.scene.feed(topic, data):
            self._write(writer, out, log_time)
        if sum(self.scene.rejected.values()) != rejected:
            for reason, n in self.scene.rejected.items():
                writer.custom_data[f'scene_rejected:{reason}'] = str(n)

    def _write(self, writer: Any, out: Derived, log_time: int) -> None:
        channel = self._channels.get(out.topic)
        if channel is None:
            topic = DERIVED[out.topic]
            qos = LATCHED_QOS if topic.latched else CONTRACT_QOS
            channel = writer.add_topic(
                topic.name,
                topic.msgtype,
                definition(topic.msgtype),
                type_hash(topic.msgtype),
                [profile_to_map(qos)],
            )
            self._channels[out.topic] = channel
        writer.write(channel, log_time, out.stamp_ns, out.data)
