"""The rclpy side of the parameter schemas: declare, re-validate on set, publish what is in force.

A node declares its schemas (``fuzzypi_common.parameters``) once with :func:`declare_all`. Every
later change goes through :func:`validate_changes`: read-only keys are refused ("restart"), the
others are merged with the values in force and handed to the node's own builder - the same one it
started with - so a change is accepted only if the node could have started with it, and the
builder's error (naming the key) is the reason given to the caller.

What is in force is published on ``~/effective_parameters`` (``std_msgs/String``, YAML, latched)
at start and after each accepted change: the flat parameters plus the text of every file they
name (URDF, rules, trajectory). A recorded run therefore carries everything that
``replay_check`` needs to recompute it.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from typing import Any

import yaml
from fuzzypi_common.parameters import declare, names, read_only
from fuzzypi_common.qos import LATCHED_QOS
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import String

from fuzzypi_control.errors import ConfigError

EFFECTIVE_TOPIC = '~/effective_parameters'
STANDARD = ('use_sim_time',)  # rclpy's own parameters, never ours to refuse


def declare_all(node: Node, schemas: Iterable[type]) -> dict[str, Any]:
    """Declare every field of ``schemas`` on ``node``; the flat values it got."""
    values: dict[str, Any] = {}
    for schema in schemas:
        values.update(declare(node, schema))
    return values


def validate_changes(
    params: list[Parameter],
    values: Mapping[str, Any],
    start_only: Iterable[str],
    build: Callable[[dict[str, Any]], Any],
) -> tuple[SetParametersResult, dict[str, Any] | None]:
    """(result, the new flat values or None): ``build(candidate)`` must not raise ConfigError."""
    frozen = set(start_only)
    changes = {}
    for p in params:
        if p.name in STANDARD:
            continue
        if p.name in frozen or p.name not in values:
            reason = f'{p.name}: read at start only; restart the node to change it'
            return SetParametersResult(successful=False, reason=reason), None
        changes[p.name] = p.value
    if not changes:
        return SetParametersResult(successful=True), None
    candidate = {**values, **changes}
    try:
        build(candidate)
    except ConfigError as exc:
        return SetParametersResult(successful=False, reason=str(exc)), None
    return SetParametersResult(successful=True), candidate


def start_only(*schemas: type, always: Iterable[str] = ()) -> frozenset[str]:
    """The keys of ``schemas`` that cannot change at run time: every key of a schema given in
    ``always`` form (e.g. the robot) plus each field marked ``read_only``."""
    out: set[str] = set(always)
    for schema in schemas:
        out |= read_only(schema)
    return frozenset(out)


def all_names(*schemas: type) -> frozenset[str]:
    return frozenset(n for s in schemas for n in names(s))


class EffectiveParameters:
    """The latched ``~/effective_parameters`` publisher of a node."""

    def __init__(self, node: Node) -> None:
        self._node = node
        self._pub = node.create_publisher(String, EFFECTIVE_TOPIC, LATCHED_QOS)

    def publish(self, values: Mapping[str, Any], documents: Mapping[str, str]) -> None:
        text = effective_document(self._node.get_name(), values, documents)
        self._pub.publish(String(data=text))


def effective_document(node: str, values: Mapping[str, Any], documents: Mapping[str, str]) -> str:
    """The YAML of ``~/effective_parameters``: ``{node, parameters, documents}``."""
    flat = {k: (list(v) if isinstance(v, tuple) else v) for k, v in values.items()}
    doc = {'node': node, 'parameters': flat, 'documents': dict(documents)}
    return yaml.safe_dump(doc, sort_keys=True)


def parse_effective_document(text: str) -> tuple[str, dict[str, Any], dict[str, str]]:
    """(node, parameters, documents) of a recorded ``~/effective_parameters``."""
    try:
        doc = yaml.safe_load(text)
        return str(doc['node']), dict(doc['parameters']), dict(doc['documents'])
    except (yaml.YAMLError, KeyError, TypeError) as exc:
        raise ConfigError(f'effective_parameters: not a parameter document: {exc}') from exc
