"""Write a rosbag2 MCAP bag: a folder with ``<folder>.mcap`` and ``metadata.yaml``. No rclpy.

The MCAP is written with the ``mcap`` library (profile ``ros2``, schemas ``ros2msg``, messages
``cdr``, channel metadata ``offered_qos_profiles`` and ``topic_type_hash``, chunk CRCs on,
optional zstd chunk compression). Chunks go to the operating system as soon as they are closed
(write-through stream), so a killed recorder leaves every closed chunk readable;
:meth:`BagWriter.flush` closes the open chunk early to bound what a SIGKILL can lose.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from mcap.writer import CompressionType, Writer

from .errors import ConfigError
from .metadata import TopicRecord, dump_info, metadata_document, qos_yaml, write_metadata

LIBRARY = 'fuzzypi_bag-0.1.0'
COMPRESSIONS = {'none': CompressionType.NONE, 'zstd': CompressionType.ZSTD}


@dataclass(frozen=True)
class WriterOptions:
    """How the .mcap is written.

    ``compression``: ``'none'`` or ``'zstd'`` (storage level: each chunk compressed, the kind
    Foxglove and rosbag2 read). ``chunk_size``: bytes of messages per chunk before it is closed
    (rosbag2 uses 768 KiB; smaller loses less on SIGKILL).
    """

    compression: str = 'none'
    chunk_size: int = 256 * 1024

    def __post_init__(self) -> None:
        if self.compression not in COMPRESSIONS:
            raise ConfigError(
                f'compression {self.compression!r} is not one of {sorted(COMPRESSIONS)}.'
            )
        if not 1024 <= self.chunk_size <= 1 << 30:
            raise ConfigError(f'chunk_size {self.chunk_size} is not within 1 KiB .. 1 GiB.')


class _WriteThrough:
    """A file stream that hands every write to the OS at once (no user-space buffer)."""

    def __init__(self, path: Path) -> None:
        self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        self._pos = 0

    def write(self, data: bytes | memoryview) -> int:
        view = memoryview(data)
        while view:
            n = os.write(self._fd, view)
            view = view[n:]
            self._pos += n
        return len(data)

    def tell(self) -> int:
        return self._pos

    def flush(self) -> None:
        pass

    def close(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1


class BagWriter:
    """A new bag folder; add topics, write messages, then :meth:`close` (finalises everything).

    >>> w = BagWriter(Path('run1'))  # creates run1/run1.mcap
    >>> ch = w.add_topic('/joint_states', 'sensor_msgs/msg/JointState', definition, 'RIHS01_..')
    >>> w.write(ch, log_time_ns, publish_time_ns, cdr_bytes); w.close()
    """

    def __init__(
        self,
        folder: Path,
        options: WriterOptions = WriterOptions(),
        *,
        file_name: str | None = None,
    ) -> None:
        self.folder = Path(folder)
        if file_name is None:
            if self.folder.exists():
                raise ConfigError(f'{self.folder} exists already, not overwriting.')
            self.folder.mkdir(parents=True)
            file_name = f'{self.folder.name}.mcap'
        else:  # a named file in a folder that may exist (bag_recover in place)
            self.folder.mkdir(parents=True, exist_ok=True)
        self.mcap_path = self.folder / file_name
        if self.mcap_path.exists():
            raise ConfigError(f'{self.mcap_path} exists already, not overwriting.')
        self._stream = _WriteThrough(self.mcap_path)
        self._writer = Writer(
            self._stream,
            chunk_size=options.chunk_size,
            compression=COMPRESSIONS[options.compression],
            enable_crcs=True,
        )
        self._writer.start(profile='ros2', library=LIBRARY)
        self._schemas: dict[str, int] = {}
        self.topics: dict[int, TopicRecord] = {}
        self.start_ns = 2**63 - 1
        self.end_ns = 0
        self.custom_data: dict[str, str] = {}
        self.closed = False

    def add_topic(
        self,
        topic: str,
        msgtype: str,
        definition: str,
        type_hash: str = '',
        qos_profiles: Sequence[dict] = (),
    ) -> int:
        """Register a topic (its schema once per type); return the channel id to write to."""
        schema_id = self._schemas.get(msgtype)
        if schema_id is None:
            schema_id = self._writer.register_schema(msgtype, 'ros2msg', definition.encode())
            self._schemas[msgtype] = schema_id
        meta = {'offered_qos_profiles': qos_yaml(qos_profiles)}
        if type_hash:
            meta['topic_type_hash'] = type_hash
        channel = self._writer.register_channel(topic, 'cdr', schema_id, meta)
        self.topics[channel] = TopicRecord(topic, msgtype, list(qos_profiles), type_hash)
        return channel

    def write(self, channel: int, log_time: int, publish_time: int, data: bytes) -> None:
        """Append one serialized message; times in ns (log = receive, publish = source)."""
        self._writer.add_message(channel, log_time, data, publish_time)
        self.topics[channel].message_count += 1
        if log_time < self.start_ns:
            self.start_ns = log_time
        if log_time > self.end_ns:
            self.end_ns = log_time

    def flush(self) -> None:
        """Close the open chunk now and hand it to the OS (no-op without new messages)."""
        self._writer.flush()

    def counts(self) -> dict[str, int]:
        """Messages written per topic so far."""
        return {t.name: t.message_count for t in self.topics.values()}

    def close(self) -> dict:
        """Write the summary, the rosbag2 metadata record and metadata.yaml; return the latter."""
        if self.closed:
            raise ConfigError(f'{self.folder} is closed already.')
        document = metadata_document(
            mcap_name=self.mcap_path.name,
            topics=list(self.topics.values()),
            start_ns=self.start_ns,
            end_ns=self.end_ns,
            custom_data=self.custom_data,
        )
        self._writer.flush()
        self._writer.add_metadata('rosbag2', {'serialized_metadata': dump_info(document)})
        self._writer.finish()
        self._stream.close()
        write_metadata(self.folder, document)
        self.closed = True
        return document
