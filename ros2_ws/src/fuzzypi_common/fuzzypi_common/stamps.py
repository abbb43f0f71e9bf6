"""Stamps of the topic contract as integer nanoseconds (no rclpy import).

Control step k is stamped ``t_k = k * control_period`` exactly, in integer nanoseconds: every node
pairs messages of one step by that integer, never by a float. ``stamp`` below is anything with
``sec`` and ``nanosec`` (``builtin_interfaces/msg/Time``, or the rosbags type of it).
"""

from __future__ import annotations

from typing import Any, Protocol

NS_PER_S = 1_000_000_000


class StampLike(Protocol):
    sec: int
    nanosec: int


def to_ns(stamp: StampLike) -> int:
    """``builtin_interfaces/Time`` -> integer nanoseconds."""
    return stamp.sec * NS_PER_S + stamp.nanosec


def header_ns(msg: Any) -> int:
    """Integer nanoseconds of ``msg.header.stamp``."""
    return to_ns(msg.header.stamp)


def split_ns(ns: int) -> tuple[int, int]:
    """Integer nanoseconds -> ``(sec, nanosec)``, the fields of ``builtin_interfaces/Time``."""
    sec, nanosec = divmod(int(ns), NS_PER_S)
    return sec, nanosec


def set_stamp(stamp: Any, ns: int) -> Any:
    """Write ``ns`` into a Time-like ``stamp`` in place and return it."""
    stamp.sec, stamp.nanosec = split_ns(ns)
    return stamp


def period_ns(seconds: float) -> int:
    """A period given in seconds (a YAML float) as integer nanoseconds, rounded."""
    return round(float(seconds) * NS_PER_S)


def seconds(ns: int) -> float:
    """Integer nanoseconds -> float seconds (``ns * 1e-9``, the controllers' time base)."""
    return ns * 1e-9
