"""Declaring a driver node's parameters: numbers typed loosely, bad values named by key.

Numbers are declared with dynamic typing, so ``-p stop_after:=10`` (an integer on the command
line) is as good as ``10.0``; a value that is no number raises
:class:`~fuzzypi_sim.errors.SimConfigError` naming its key (the driver then exits with code 2).
"""

from __future__ import annotations

from typing import Any

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node

from fuzzypi_sim.errors import SimConfigError

LOOSE = ParameterDescriptor(dynamic_typing=True)


def declare_number(node: Node, name: str, default: float, kind: type = float) -> Any:
    """Declare ``name`` (default ``default``) on ``node`` and return its value as ``kind``."""
    value = node.declare_parameter(name, default, LOOSE).value
    if isinstance(value, bool):
        raise SimConfigError(f'{name} must be a number, got {value!r}')
    try:
        return kind(value)
    except (TypeError, ValueError) as exc:
        raise SimConfigError(f'{name} must be a number, got {value!r}') from exc
