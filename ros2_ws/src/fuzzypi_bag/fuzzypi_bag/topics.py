"""Which topics a recorder or player handles, and the classes of their types (no rclpy).

``topic_types`` entries (config/bag.yaml) are ``/topic:pkg/msg/Type`` or, for a latched topic,
``/topic:pkg/msg/Type:transient_local``; a topic with a ``_``-prefixed part is hidden.
"""

from __future__ import annotations

import importlib
from typing import NamedTuple

from .errors import ConfigError, DefinitionError
from .msgdefs import split_type

CLOCK_TOPIC = '/clock'


def message_class(msgtype: str) -> type:
    """The Python class of an installed ROS message type (DefinitionError if not installed)."""
    pkg, name = split_type(msgtype)
    try:
        return getattr(importlib.import_module(f'{pkg}.msg'), name)
    except (ImportError, AttributeError):
        raise DefinitionError(
            f'message type {msgtype} is not installed (no {pkg}.msg.{name}).'
        ) from None


class Declared(NamedTuple):
    """A ``topic_types`` entry: the type, and whether its publishers latch (transient local)."""

    msgtype: str
    latched: bool


def parse_topic_types(entries: list[str]) -> dict[str, Declared]:
    """``['/ee/pose:geometry_msgs/msg/PoseStamped', '/x:std_msgs/msg/String:transient_local']``
    -> ``{topic: Declared}``, checked. ``:transient_local`` marks a latched topic (a node's
    effective parameters): subscribed transient local, so its one message is never missed."""
    out = {}
    for entry in entries:
        topic, sep, rest = entry.partition(':')
        msgtype, _, durability = rest.partition(':')
        if not sep or not topic.startswith('/') or not msgtype:
            raise ConfigError(f'topic_types entry {entry!r} is not /topic:pkg/msg/Type.')
        if durability not in ('', 'volatile', 'transient_local'):
            raise ConfigError(
                f'topic_types entry {entry!r}: durability must be volatile or transient_local.'
            )
        split_type(msgtype)  # DefinitionError for a malformed name
        out[topic] = Declared(msgtype, durability == 'transient_local')
    return out


def is_hidden(topic: str) -> bool:
    return any(part.startswith('_') for part in topic.split('/'))
