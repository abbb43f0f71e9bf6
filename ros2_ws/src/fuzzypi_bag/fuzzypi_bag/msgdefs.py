"""Message definitions in the ``ros2msg`` form rosbag2 stores in MCAP schemas, and typestores.

A *complete* definition is the root type's ``.msg`` text followed by every type it depends on
(recursively, each once, depth first, dependencies of one file in sorted order), each preceded by
a line of 80 ``=`` and a line ``MSG: pkg/Type`` (the name as the field spells it, with the
package added for types of the same package). The texts are the installed ``.msg`` files, found
through the ament index (``share/<pkg>/msg/<Type>.msg``), so comments survive as in rosbag2.

No rclpy here: :func:`complete_definition` needs only ``ament_index_python``;
:func:`typestore_from_definitions` needs only ``rosbags``.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterable, Mapping
from functools import lru_cache
from pathlib import Path

from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from .errors import DefinitionError

SEPARATOR = '=' * 80
PRIMITIVES = frozenset({
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16', 'int32',
    'uint32', 'int64', 'uint64', 'string', 'wstring',
})  # fmt: skip
_TYPE_RE = re.compile(r'^([A-Za-z][A-Za-z0-9_]*)/(?:msg/)?([A-Za-z][A-Za-z0-9_]*)$')
_FIELD_TYPE_RE = re.compile(r'^\s*([A-Za-z][A-Za-z0-9_/]*)')


def split_type(msgtype: str) -> tuple[str, str]:
    """``'pkg/msg/Type'`` or ``'pkg/Type'`` -> ``('pkg', 'Type')``; DefinitionError otherwise."""
    match = _TYPE_RE.match(msgtype)
    if not match:
        raise DefinitionError(f'{msgtype!r} is not a message type name like pkg/msg/Type.')
    return match.group(1), match.group(2)


def installed_msg_path(msgtype: str) -> Path:
    """Path of the installed ``.msg`` file of ``msgtype`` (ament index share directory)."""
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

    pkg, name = split_type(msgtype)
    try:
        share = Path(get_package_share_directory(pkg))
    except PackageNotFoundError:
        raise DefinitionError(
            f'message package {pkg!r} of type {msgtype} is not installed '
            '(not on AMENT_PREFIX_PATH).'
        ) from None
    path = share / 'msg' / f'{name}.msg'
    if not path.is_file():
        raise DefinitionError(f'no definition of {msgtype}: {path} does not exist.')
    return path


def dependencies(text: str, package: str) -> list[str]:
    """Non-primitive field types of one ``.msg`` text as ``pkg/Type``, sorted, each once."""
    deps = set()
    for raw in text.splitlines():
        line = raw.split('#', 1)[0]
        match = _FIELD_TYPE_RE.match(line)
        if not match or len(line.split()) < 2:
            continue
        typ = match.group(1)
        if typ in PRIMITIVES:
            continue
        if '/' not in typ:
            typ = f'{package}/{typ}'
        elif typ.count('/') == 2:
            pkg, _, name = typ.split('/')
            typ = f'{pkg}/{name}'
        deps.add(typ)
    return sorted(deps)


def compose_definition(msgtype: str, load: Callable[[str], str]) -> str:
    """Complete ros2msg definition of ``msgtype``, each ``.msg`` text given by ``load(type)``."""
    seen: set[str] = set()

    def expand(typ: str) -> str:
        pkg, _ = split_type(typ)
        text = load(typ)
        out = text
        for dep in dependencies(text, pkg):
            if dep in seen:
                continue
            seen.add(dep)
            out += f'\n{SEPARATOR}\nMSG: {dep}\n' + expand(dep)
        return out

    return expand(msgtype)


@lru_cache(maxsize=256)
def complete_definition(msgtype: str) -> str:
    """Complete ros2msg definition of an installed type, e.g. ``sensor_msgs/msg/JointState``."""
    return compose_definition(msgtype, lambda t: installed_msg_path(t).read_text('utf-8'))


def typestore_from_definitions(definitions: Mapping[str, str] | Iterable[tuple[str, str]]):
    """A rosbags typestore holding exactly the given ``{msgtype: complete ros2msg text}``."""
    store: Typestore = get_typestore(Stores.EMPTY)
    items = definitions.items() if isinstance(definitions, Mapping) else definitions
    for msgtype, text in items:
        try:
            store.register(get_types_from_msg(text, msgtype))
        except Exception as exc:  # rosbags raises several parser/typesys errors
            raise DefinitionError(f'cannot parse the definition of {msgtype}: {exc}') from None
    return store


def installed_typestore(msgtypes: Iterable[str]):
    """A rosbags typestore of installed types (and their dependencies), from their .msg files."""
    return typestore_from_definitions({t: complete_definition(t) for t in msgtypes})
