"""QoS between rclpy profiles and the rosbag2 v9 maps of metadata.yaml (needs rclpy)."""

from __future__ import annotations

from collections.abc import Sequence

from rclpy.duration import Duration
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
)

from .metadata import duration_map


def profile_to_map(qos: QoSProfile) -> dict:
    """One offered QoS profile as rosbag2 v9 stores it (string enums, ``{sec, nsec}``)."""

    def dur(d: Duration) -> dict:
        return duration_map(d.nanoseconds)

    return {
        'history': HistoryPolicy(qos.history).name.lower(),
        'depth': int(qos.depth),
        'reliability': ReliabilityPolicy(qos.reliability).name.lower(),
        'durability': DurabilityPolicy(qos.durability).name.lower(),
        'deadline': dur(qos.deadline),
        'lifespan': dur(qos.lifespan),
        'liveliness': LivelinessPolicy(qos.liveliness).name.lower(),
        'liveliness_lease_duration': dur(qos.liveliness_lease_duration),
        'avoid_ros_namespace_conventions': bool(qos.avoid_ros_namespace_conventions),
    }


def subscription_qos(offered: Sequence[QoSProfile], depth: int) -> QoSProfile:
    """The recorder's QoS for a topic, matched to its publishers (as rosbag2 adapts it).

    Reliable only if every publisher is reliable (a reliable reader does not match a
    best-effort writer); transient-local only if every publisher is. ``depth`` is the
    reader's history: large, so a slow callback does not overwrite unread samples.
    """
    reliable = bool(offered) and all(q.reliability == ReliabilityPolicy.RELIABLE for q in offered)
    latched = bool(offered) and all(
        q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in offered
    )
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


def publisher_qos(profiles: Sequence[dict], default_depth: int = 10) -> QoSProfile:
    """The player's QoS for a topic from the stored offered profiles (first one wins).

    Reliability and durability are taken over (unknown: reliable / volatile); the depth is the
    recorded one but at least ``default_depth`` (DDS reports 0 for other processes' writers,
    and a reliable keep-last writer drops unacknowledged samples once its history is full).
    Deadline, lifespan and liveliness stay at their defaults.
    """
    first = profiles[0] if profiles else {}
    reliability = (
        ReliabilityPolicy.BEST_EFFORT
        if first.get('reliability') in ('best_effort', 2)
        else ReliabilityPolicy.RELIABLE
    )
    durability = (
        DurabilityPolicy.TRANSIENT_LOCAL
        if first.get('durability') in ('transient_local', 1)
        else DurabilityPolicy.VOLATILE
    )
    depth = first.get('depth')
    depth = depth if isinstance(depth, int) and depth > 0 else default_depth
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=max(depth, default_depth),
        reliability=reliability,
        durability=durability,
    )
