"""Node parameters declared once: a frozen dataclass is a node's parameter schema.

Each field is one ROS parameter: its name, its type (the annotation), its default (none: the
parameter is required, normally from ``config/robot.yaml`` or the node's own YAML), a one-line
description and its bounds (:func:`param`). The same schema serves the node (declared at start,
every change re-validated before it is accepted) and the ROS-free runners (the batch runner and
``replay_check`` parse the same YAML through :func:`parse`), so a value means the same everywhere
and a bad one is refused with a message that starts with its key::

    @dataclass(frozen=True)
    class Limits:
        speed_limit: float = param(0.5, 'Cartesian speed limit [m/s], 0 = none', minimum=0.0)

    limits = parse(Limits, {'speed_limit': 0.3}, ConfigError)   # from any mapping
    values = declare(node, Limits)                              # rclpy node: declared + read

Supported annotations: ``bool``, ``int``, ``float`` (finite), ``str``, an ``Enum`` of strings,
``tuple[float, ...]`` / ``tuple[int, ...]`` / ``tuple[str, ...]`` and fixed-length tuples such as
``tuple[float, float, float]``. Cross-field checks belong in the dataclass's ``__post_init__``.
"""

from __future__ import annotations

import dataclasses
import math
import typing
from collections.abc import Mapping, Sequence
from enum import Enum
from typing import Any, TypeVar

T = TypeVar('T')
_MISSING = dataclasses.MISSING


def param(
    default: Any = _MISSING,
    doc: str = '',
    *,
    minimum: float | None = None,
    above: float | None = None,
    read_only: bool = False,
) -> Any:
    """A schema field: ``default`` (none = required), ``doc`` (description with its unit),
    ``minimum`` (>=) / ``above`` (>) bounds for numbers, ``read_only`` (read at start only)."""
    meta = {'doc': doc, 'minimum': minimum, 'above': above, 'read_only': read_only}
    return dataclasses.field(default=default, metadata=meta)


def names(schema: type) -> tuple[str, ...]:
    """The parameter names of ``schema``, in declaration order."""
    return tuple(f.name for f in dataclasses.fields(schema))


def read_only(schema: type) -> frozenset[str]:
    """The parameters of ``schema`` that are read at start only."""
    return frozenset(f.name for f in dataclasses.fields(schema) if f.metadata.get('read_only'))


def defaults(schema: type) -> dict[str, Any]:
    """Every default of ``schema`` as a ROS parameter value (lists for tuples, str for enums);
    a required field maps to None."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(schema):
        value = None if f.default is _MISSING else f.default
        out[f.name] = _to_ros(value)
    return out


def parse(schema: type[T], values: Mapping[str, Any], error: type[Exception]) -> T:
    """Build ``schema`` from ``values`` (keys that are not fields are ignored).

    Missing keys take the field's default; a required field that is missing, a value of the wrong
    type or out of bounds raises ``error`` with a message that starts with the key.
    """
    hints = typing.get_type_hints(schema)
    kwargs: dict[str, Any] = {}
    for f in dataclasses.fields(schema):  # type: ignore[arg-type]  # a dataclass by contract
        value = values.get(f.name)
        if value is None:
            if f.default is _MISSING:
                raise error(f'{f.name}: missing (required parameter: {f.metadata.get("doc", "")})')
            continue
        try:
            converted = _convert(value, hints[f.name], f.name, f.metadata)
        except (TypeError, ValueError) as exc:
            raise error(str(exc)) from exc
        kwargs[f.name] = converted
    try:
        return schema(**kwargs)
    except (TypeError, ValueError) as exc:
        if isinstance(exc, error):
            raise
        raise error(str(exc)) from exc


def declare(node: Any, schema: type) -> dict[str, Any]:
    """Declare every field of ``schema`` on an rclpy ``node`` and return the values it got.

    Dynamically typed (``kp: [1, 1, 1]`` in YAML is as good as ``[1.0, 1.0, 1.0]``); the types
    are checked by :func:`parse`, at start and on every change.
    """
    from rcl_interfaces.msg import ParameterDescriptor  # rclpy side only

    out = {}
    for f, (name, default) in zip(
        dataclasses.fields(schema), defaults(schema).items(), strict=True
    ):
        descriptor = ParameterDescriptor(
            description=str(f.metadata.get('doc', '')),
            dynamic_typing=True,
            read_only=False,
        )
        if node.has_parameter(name):
            out[name] = node.get_parameter(name).value
        else:
            out[name] = node.declare_parameter(name, default, descriptor).value
    return out


def _to_ros(value: Any) -> Any:
    if isinstance(value, Enum):
        return value.value
    if isinstance(value, tuple):
        return [_to_ros(v) for v in value]
    return value


def _convert(value: Any, hint: Any, key: str, meta: Mapping[str, Any]) -> Any:
    origin = typing.get_origin(hint)
    if origin is tuple:
        args = typing.get_args(hint)
        if isinstance(value, (str, bytes)) or not isinstance(value, Sequence):
            raise ValueError(f'{key}: expected a list, got {value!r}')
        if len(args) == 2 and args[1] is Ellipsis:
            item_types = [args[0]] * len(value)
        else:
            if len(value) != len(args):
                raise ValueError(f'{key}: expected {len(args)} values, got {list(value)!r}')
            item_types = list(args)
        pairs = enumerate(zip(value, item_types, strict=True))
        return tuple(_convert(v, t, f'{key}[{i}]', meta) for i, (v, t) in pairs)
    if isinstance(hint, type) and issubclass(hint, Enum):
        try:
            return hint(value)
        except ValueError as exc:
            choices = [m.value for m in hint]
            raise ValueError(f'{key}: {value!r} is not one of {choices}') from exc
    if hint is bool:
        if not isinstance(value, bool):
            raise ValueError(f'{key}: expected true or false, got {value!r}')
        return value
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ValueError(f'{key}: expected a whole number, got {value!r}')
        lo, above = meta.get('minimum'), meta.get('above')
        if (lo is not None and value < lo) or (above is not None and not value > above):
            bound = f'>= {lo}' if lo is not None else f'> {above}'
            raise ValueError(f'{key}: expected a whole number {bound}, got {value!r}')
        return value
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f'{key}: expected a number, got {value!r}')
        lo, above = meta.get('minimum'), meta.get('above')
        if not math.isfinite(value) or (lo is not None and value < lo):
            bound = f' >= {lo}' if lo is not None else ''
            raise ValueError(f'{key}: expected a finite number{bound}, got {value!r}')
        if above is not None and not value > above:
            raise ValueError(f'{key}: expected a finite number > {above}, got {value!r}')
        return float(value)
    if hint is str:
        if not isinstance(value, str):
            raise ValueError(f'{key}: expected a string, got {value!r}')
        return value
    raise TypeError(f'{key}: unsupported parameter type {hint!r}')  # a schema bug, not input


@dataclasses.dataclass(frozen=True)
class RobotParameters:
    """``config/robot.yaml``: the robot, shared by every node (no defaults: one source)."""

    urdf_path: str = param(doc='robot model (URDF); relative paths: fuzzypi_common.paths')
    world_frame: str = param(doc='frame of every world-frame message (REP-103)')
    base_link: str = param(doc="base of the arm chain: the torso (the paper's base frame)")
    ee_link: str = param(doc='end-effector frame: the tool flange of the controlled arm')
    arm_joints: tuple[str, ...] = param(doc='controlled arm joints, proximal to distal')
    control_period: float = param(doc='one control step of the whole graph [s]', above=0.0)
    arm_acceleration_limits: tuple[float, ...] = param(
        (), 'per arm joint [rad/s^2], arm_joints order; empty = none', above=0.0
    )

    def __post_init__(self) -> None:
        if not self.arm_joints or any(not j for j in self.arm_joints):
            raise ValueError(f'arm_joints: expected joint names, got {list(self.arm_joints)}')
        if len(set(self.arm_joints)) != len(self.arm_joints):
            raise ValueError(f'arm_joints: names repeat: {list(self.arm_joints)}')
        limits = self.arm_acceleration_limits
        if limits and len(limits) != len(self.arm_joints):
            raise ValueError(
                f'arm_acceleration_limits: {len(limits)} values for {len(self.arm_joints)} '
                f'arm_joints (one per joint, or none)'
            )
