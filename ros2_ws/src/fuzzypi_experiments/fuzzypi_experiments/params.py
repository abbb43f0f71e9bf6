"""Read node parameters from the same ROS 2 parameter YAML files the nodes are started with.

The batch runner must see exactly what each node sees, so it resolves a node's parameters the
way rclpy does for ``--params-file A --params-file B -p name:=value``: the wildcard sections
(``/**``) of all files in order, then the node's own sections (``name`` or ``/name``) of all files
in order, a later value replacing an earlier one. A node's own section therefore beats a wildcard
value even from a later file, and a plain ``-p name:=value`` (a wildcard rule) does not beat it:
use ``-p <node>:name:=value`` for that, as ``overrides`` here always wins.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping
from typing import Any

import yaml
from fuzzypi_common.paths import resolve_path  # the one rule for path parameters


class ParamsError(ValueError):
    """A parameter file cannot be used."""


def node_parameters(
    node_name: str,
    files: Iterable[str | os.PathLike[str]],
    overrides: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """Parameters of node ``node_name`` from ROS 2 parameter files, then ``overrides``."""
    wildcard: dict[str, Any] = {}
    own: dict[str, Any] = {}
    for file in files:
        path = resolve_path(file)
        try:
            doc = yaml.safe_load(path.read_text()) or {}
        except FileNotFoundError as exc:
            raise ParamsError(f'{path}: parameter file not found') from exc
        except yaml.YAMLError as exc:
            raise ParamsError(f'{path}: not valid YAML: {exc}') from exc
        if not isinstance(doc, dict):
            raise ParamsError(f'{path}: top level must map node names to sections')
        for key, target in (('/**', wildcard), (node_name, own), (f'/{node_name}', own)):
            section = doc.get(key)
            if section is None:
                continue
            values = section.get('ros__parameters') if isinstance(section, dict) else None
            if not isinstance(values, dict):
                raise ParamsError(f'{path}: section {key!r} has no ros__parameters mapping')
            target.update(_flatten(values))
    return {**wildcard, **own, **(overrides or {})}


def _flatten(values: Mapping[str, Any], prefix: str = '') -> dict[str, Any]:
    """Nested parameter maps become dotted names, as rclpy declares them."""
    flat: dict[str, Any] = {}
    for key, value in values.items():
        name = f'{prefix}{key}'
        if isinstance(value, dict):
            flat.update(_flatten(value, f'{name}.'))
        else:
            flat[name] = value
    return flat
