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
from collections.abc import Collection, Iterable, Mapping
from pathlib import Path
from typing import Any

import yaml
from fuzzypi_common.paths import resolve_path  # the one rule for path parameters

# libyaml's parser where PyYAML has it (the same documents, a tenth of the time: every batch run
# reads its nodes' parameter files again), else PyYAML's own.
_LOADER = getattr(yaml, 'CSafeLoader', yaml.SafeLoader)


class ParamsError(ValueError):
    """A parameter file cannot be used."""


def load_mapping(
    path: Path,
    error: type[Exception],
    *,
    expected: str,
    known_keys: Collection[str] | None = None,
    empty_is_empty: bool = False,
) -> dict[str, Any]:
    """The YAML mapping in file ``path``; else ``error`` naming the file and the cause.

    ``expected`` says what the top level should be; ``known_keys``, when given, are the only keys
    allowed there; ``empty_is_empty``: an empty file reads as ``{}`` instead of being refused.
    """
    try:
        doc = yaml.load(path.read_text(), Loader=_LOADER)
    except OSError as exc:
        raise error(f'{path}: cannot read: {exc.strerror}') from exc
    except yaml.YAMLError as exc:
        raise error(f'{path}: not valid YAML: {exc}') from exc
    if doc is None and empty_is_empty:
        return {}
    if not isinstance(doc, Mapping):
        raise error(f'{path}: expected {expected}')
    if known_keys is not None:
        unknown = set(doc) - set(known_keys)
        if unknown:
            raise error(f'{path}: unknown key(s) {sorted(unknown)}; known: {sorted(known_keys)}')
    return dict(doc)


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
        doc = load_mapping(
            path,
            ParamsError,
            expected='a mapping of node names to sections',
            empty_is_empty=True,
        )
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
