"""Read rosbag2 MCAP bags without ROS: topics, raw or deserialized messages, numpy arrays.

This module imports no rclpy; it is what analysis code uses. A bag is a folder holding
``metadata.yaml`` and one ``.mcap`` (as rosbag2 writes it), a folder holding a single ``.mcap``
without metadata, or a ``.mcap`` file. Messages are decoded with a rosbags typestore built from
the definitions stored *in the bag*, so no ROS install is needed to read it.

API::

    from fuzzypi_bag.reader import BagReader

    with BagReader('bags/run1') as bag:          # BagFormatError if foreign/damaged/unindexed
        bag.topics                               # {name: TopicInfo(name, msgtype, count, ...)}
        bag.start_ns, bag.end_ns, bag.duration_ns, bag.message_count
        for m in bag.raw(['/joint_states']):     # RawMessage(topic, log_time, publish_time, data)
            ...
        for m in bag.messages('/ee/pose'):       # Message(log_time, publish_time, msg)
            m.msg.pose.position.x
        a = bag.arrays('/ee/pose', {'t': 'header.stamp', 'x': 'pose.position.x',
                                    'y': 'pose.position.y', 'z': 'pose.position.z'})
        a['t'], a['x'], a['log_time'], a['publish_time']   # numpy arrays, one row per message

Field paths are attribute chains with optional indices (``'axes[0].kp'``, ``'position'``);
a Time/Duration (``sec`` + ``nanosec``) becomes float seconds, a sequence becomes one row of a
2-D array. All times are int nanoseconds except those converted by :meth:`BagReader.arrays`
(``log_time``/``publish_time`` stay int64 ns there too).
"""

from __future__ import annotations

import re
import struct
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from fuzzypi_common.stamps import seconds, to_ns
from mcap.exceptions import McapError
from mcap.reader import make_reader
from zstandard import ZstdError

from .errors import BagFormatError, DefinitionError, UnknownTypeError
from .metadata import METADATA_FILE, parse_qos_yaml, read_metadata
from .msgdefs import typestore_from_definitions

MCAP_MAGIC = b'\x89MCAP0\r\n'
# What the mcap library and its decompressors raise on damaged bytes (lz4: RuntimeError).
DAMAGE_ERRORS = (
    McapError, ValueError, EOFError, OSError, KeyError, IndexError, struct.error, ZstdError,
    RuntimeError, MemoryError,  # a damaged length field can ask for any size
    OverflowError,  # ... or one beyond what a read can take (a length of 2**63 and more)
)  # fmt: skip


@dataclass(frozen=True)
class TopicInfo:
    """One topic of a bag."""

    name: str
    msgtype: str
    count: int
    qos_profiles: list[dict] = field(default_factory=list)
    type_hash: str = ''
    definition: str | None = None  # complete ros2msg text, None when the bag holds none


class RawMessage(NamedTuple):
    topic: str
    log_time: int
    publish_time: int
    data: bytes


class Message(NamedTuple):
    log_time: int
    publish_time: int
    msg: Any


def resolve_bag(path: str | Path) -> tuple[Path | None, Path]:
    """``(folder or None, .mcap file)`` of a bag path; BagFormatError if there is none."""
    path = Path(path)
    if path.is_dir():
        if (path / METADATA_FILE).is_file():
            info = read_metadata(path)
            files = info['relative_file_paths']
            if len(files) != 1:
                raise BagFormatError(f'{path}: {len(files)} storage files; split bags unsupported.')
            mcap = path / files[0]
            if not mcap.is_file():
                raise BagFormatError(f'{path}: metadata names {files[0]}, which does not exist.')
            return path, mcap
        found = sorted(path.glob('*.mcap'))
        if len(found) != 1:
            raise BagFormatError(
                f'{path}: no metadata.yaml and {len(found)} .mcap files (expected one).'
            )
        return path, found[0]
    if path.is_file():
        return None, path
    raise BagFormatError(f'{path} does not exist.')


def _check_magic(mcap: Path) -> None:
    size = mcap.stat().st_size
    with mcap.open('rb') as f:
        head = f.read(8)
        f.seek(max(0, size - 8))
        tail = f.read(8)
    if head != MCAP_MAGIC:
        raise BagFormatError(f'{mcap}: not an MCAP file (bad magic at the start).')
    if size < 16 or tail != MCAP_MAGIC:
        raise BagFormatError(
            f'{mcap}: MCAP file has no footer (truncated, or the recorder was killed); '
            'run bag_recover on it.'
        )


class BagReader:
    """An open bag (see the module docstring). Use as a context manager."""

    def __init__(self, path: str | Path, *, validate_crcs: bool = True) -> None:
        self.folder, self.mcap_path = resolve_bag(path)
        self.metadata = (
            read_metadata(self.folder)
            if self.folder and (self.folder / METADATA_FILE).is_file()
            else None
        )
        _check_magic(self.mcap_path)
        self._file = self.mcap_path.open('rb')
        try:
            self._reader = make_reader(self._file, validate_crcs=validate_crcs)
            header = self._reader.get_header()
            summary = self._reader.get_summary()
        except DAMAGE_ERRORS as exc:
            self._file.close()
            raise BagFormatError(f'{self.mcap_path}: damaged MCAP ({exc}).') from None
        if summary is None:
            self._file.close()
            raise BagFormatError(
                f'{self.mcap_path}: MCAP has no summary/index; run bag_recover on it.'
            )
        if header.profile != 'ros2':
            self._file.close()
            raise BagFormatError(
                f'{self.mcap_path}: MCAP profile {header.profile!r}, not a ROS 2 bag (ros2).'
            )
        self._summary = summary
        self._typestore = None
        self.topics = self._topics()

    def _topics(self) -> dict[str, TopicInfo]:
        summary = self._summary
        stats = summary.statistics
        counts: dict[str, int] = {}
        for cid, ch in summary.channels.items():
            n = stats.channel_message_counts.get(cid, 0) if stats else 0
            counts[ch.topic] = counts.get(ch.topic, 0) + n
        meta_qos = {}
        if self.metadata:
            for t in self.metadata.get('topics_with_message_count') or []:
                tm = t.get('topic_metadata', {})
                meta_qos[tm.get('name')] = tm.get('offered_qos_profiles')
        topics: dict[str, TopicInfo] = {}
        for ch in summary.channels.values():
            if ch.message_encoding != 'cdr':
                raise BagFormatError(
                    f'{self.mcap_path}: topic {ch.topic} has message encoding '
                    f'{ch.message_encoding!r}, not cdr.'
                )
            schema = summary.schemas.get(ch.schema_id) if ch.schema_id else None
            if schema is None:
                msgtype = ch.metadata.get('type', '') or '<no schema>'
                definition = None
            else:
                msgtype = schema.name
                definition = (
                    schema.data.decode('utf-8', 'replace')
                    if schema.encoding == 'ros2msg' and schema.data
                    else None
                )
            qos = meta_qos.get(ch.topic)
            if not isinstance(qos, list):
                qos = parse_qos_yaml(ch.metadata.get('offered_qos_profiles', ''))
            if ch.topic in topics:
                continue  # a second channel of one topic (another publisher set): counted above
            topics[ch.topic] = TopicInfo(
                ch.topic,
                msgtype,
                counts[ch.topic],
                qos,
                ch.metadata.get('topic_type_hash', ''),
                definition,
            )
        return topics

    # -- bag-wide facts -------------------------------------------------------------------
    @property
    def message_count(self) -> int:
        return sum(t.count for t in self.topics.values())

    @property
    def start_ns(self) -> int:
        stats = self._summary.statistics
        return stats.message_start_time if stats and stats.message_count else 0

    @property
    def end_ns(self) -> int:
        stats = self._summary.statistics
        return stats.message_end_time if stats and stats.message_count else 0

    @property
    def duration_ns(self) -> int:
        return self.end_ns - self.start_ns

    @property
    def chunk_count(self) -> int:
        return len(self._summary.chunk_indexes)

    @property
    def compression(self) -> str:
        kinds = sorted({c.compression or 'none' for c in self._summary.chunk_indexes})
        return ','.join(kinds) or 'none'

    def undefined_types(self) -> list[tuple[str, str]]:
        """``(topic, type)`` of topics whose type has no usable definition in the bag."""
        return [(t.name, t.msgtype) for t in self.topics.values() if t.definition is None]

    # -- messages -------------------------------------------------------------------------
    def raw(
        self, topics: Iterable[str] | None = None, start_ns: int | None = None
    ) -> Iterator[RawMessage]:
        """Serialized messages in log-time order (optionally some topics, from ``start_ns``)."""
        wanted = None if topics is None else list(topics)
        try:
            for _schema, channel, msg in self._reader.iter_messages(
                topics=wanted, starting_at=start_ns, log_time_order=True
            ):
                yield RawMessage(channel.topic, msg.log_time, msg.publish_time, msg.data)
        except DAMAGE_ERRORS as exc:
            raise BagFormatError(f'{self.mcap_path}: damaged chunk ({exc}).') from None

    @property
    def typestore(self):
        """rosbags typestore of every type defined in the bag (built on first use)."""
        if self._typestore is None:
            missing = self.undefined_types()
            if missing:
                raise UnknownTypeError(
                    f'{self.mcap_path}: no message definition for '
                    + ', '.join(f'{t} ({m})' for t, m in missing)
                )
            defs = {t.msgtype: t.definition for t in self.topics.values()}
            self._typestore = typestore_from_definitions(defs)
        return self._typestore

    def messages(self, topic: str) -> Iterator[Message]:
        """Deserialized messages of one topic, in log-time order."""
        info = self.topics.get(topic)
        if info is None:
            raise BagFormatError(
                f'{self.mcap_path}: no topic {topic!r} (has {sorted(self.topics)}).'
            )
        store = self.typestore
        for m in self.raw([topic]):
            try:
                msg = store.deserialize_cdr(m.data, info.msgtype)
            except Exception as exc:  # rosbags raises plain errors on bad CDR
                raise DefinitionError(
                    f'{topic}: message at {m.log_time} ns does not decode as {info.msgtype}: {exc}'
                ) from None
            yield Message(m.log_time, m.publish_time, msg)

    def arrays(
        self, topic: str, fields: Mapping[str, str] | Sequence[str] = ()
    ) -> dict[str, np.ndarray]:
        """Fields of every message of ``topic`` as numpy arrays (see the module docstring)."""
        named = dict(fields) if isinstance(fields, Mapping) else {f: f for f in fields}
        getters = {name: _compile_path(path) for name, path in named.items()}
        cols: dict[str, list] = {name: [] for name in named}
        log, pub = [], []
        for m in self.messages(topic):
            log.append(m.log_time)
            pub.append(m.publish_time)
            for name, get in getters.items():
                cols[name].append(_to_number(get(m.msg)))
        out = {name: np.asarray(v, dtype=float) for name, v in cols.items()}
        out['log_time'] = np.asarray(log, dtype=np.int64)
        out['publish_time'] = np.asarray(pub, dtype=np.int64)
        return out

    def close(self) -> None:
        self._file.close()

    def __enter__(self) -> BagReader:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


_STEP_RE = re.compile(r'([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)')


def _compile_path(path: str):
    steps: list[str | int] = []
    for part in path.split('.'):
        match = _STEP_RE.fullmatch(part)
        if not match:
            raise DefinitionError(f'bad field path {path!r} (near {part!r}).')
        steps.append(match.group(1))
        steps.extend(int(i) for i in re.findall(r'\[(\d+)\]', match.group(2)))

    def get(msg: Any) -> Any:
        value = msg
        for step in steps:
            try:
                value = value[step] if isinstance(step, int) else getattr(value, step)
            except (AttributeError, IndexError, TypeError):
                raise DefinitionError(f'message has no field {path!r} (at {step!r}).') from None
        return value

    return get


def _to_number(value: Any) -> Any:
    if hasattr(value, 'sec') and hasattr(value, 'nanosec'):
        return seconds(to_ns(value))
    if isinstance(value, np.ndarray):
        return value.astype(float)
    if isinstance(value, (list, tuple)):
        return [_to_number(v) for v in value]
    return value
