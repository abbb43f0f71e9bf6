"""rosbag2 ``metadata.yaml`` (version 9) and the QoS maps it holds. No rclpy here.

Layout (rosbag2 jazzy, storage ``mcap``)::

    rosbag2_bagfile_information:
      version: 9
      storage_identifier: mcap
      duration: {nanoseconds: N}
      starting_time: {nanoseconds_since_epoch: N}
      message_count: N
      topics_with_message_count:
        - topic_metadata: {name, type, serialization_format: cdr,
                           offered_qos_profiles: [ {history: keep_last, depth: 10, ...} ],
                           type_description_hash: RIHS01_...}
          message_count: N
      compression_format: ''   # storage-level zstd is inside the .mcap chunks, not here
      compression_mode: ''
      relative_file_paths: [<name>.mcap]
      files: [{path, starting_time, duration, message_count}]
      custom_data: {key: value}  # strings
      ros_distro: jazzy
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from fuzzypi_common.stamps import NS_PER_S, split_ns

from .errors import BagFormatError

METADATA_FILE = 'metadata.yaml'
VERSION = 9
INFINITE_NS = 2**63 - 1


def duration_map(ns: int) -> dict[str, int]:
    """A QoS duration as rosbag2 v9 writes it: ``{sec, nsec}`` (infinite: 9223372036 / ...807)."""
    ns = INFINITE_NS if ns < 0 or ns > INFINITE_NS else int(ns)
    sec, nsec = split_ns(ns)
    return {'sec': sec, 'nsec': nsec}


def duration_ns(value: dict[str, int]) -> int:
    """Inverse of :func:`duration_map`."""
    return int(value.get('sec', 0)) * NS_PER_S + int(value.get('nsec', 0))


def qos_yaml(profiles: Sequence[dict]) -> str:
    """The ``offered_qos_profiles`` string stored in MCAP channel metadata (a YAML list)."""
    return yaml.safe_dump(list(profiles), sort_keys=False, default_flow_style=False).strip()


def parse_qos_yaml(text: str) -> list[dict]:
    """Inverse of :func:`qos_yaml`; tolerant: an empty or foreign value gives ``[]``."""
    if not text:
        return []
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        return []
    return [p for p in value if isinstance(p, dict)] if isinstance(value, list) else []


@dataclass
class TopicRecord:
    """One topic of a bag: what metadata.yaml says about it."""

    name: str
    msgtype: str
    qos_profiles: list[dict] = field(default_factory=list)
    type_hash: str = ''
    message_count: int = 0
    serialization_format: str = 'cdr'


def metadata_document(
    *,
    mcap_name: str,
    topics: Sequence[TopicRecord],
    start_ns: int,
    end_ns: int,
    custom_data: dict[str, str] | None = None,
) -> dict:
    """The whole metadata.yaml document as a dict, in rosbag2's key order."""
    count = sum(t.message_count for t in topics)
    if count == 0:
        start_ns = end_ns = 0
    duration = max(0, end_ns - start_ns)
    info = {
        'version': VERSION,
        'storage_identifier': 'mcap',
        'duration': {'nanoseconds': duration},
        'starting_time': {'nanoseconds_since_epoch': start_ns},
        'message_count': count,
        'topics_with_message_count': [
            {
                'topic_metadata': {
                    'name': t.name,
                    'type': t.msgtype,
                    'serialization_format': t.serialization_format,
                    'offered_qos_profiles': list(t.qos_profiles),
                    'type_description_hash': t.type_hash,
                },
                'message_count': t.message_count,
            }
            for t in topics
        ],
        'compression_format': '',
        'compression_mode': '',
        'relative_file_paths': [mcap_name],
        'files': [
            {
                'path': mcap_name,
                'starting_time': {'nanoseconds_since_epoch': start_ns},
                'duration': {'nanoseconds': duration},
                'message_count': count,
            }
        ],
        'custom_data': dict(custom_data or {}),
        'ros_distro': os.environ.get('ROS_DISTRO') or 'jazzy',
    }
    return {'rosbag2_bagfile_information': info}


def dump_info(document: dict) -> str:
    """YAML text of the ``rosbag2_bagfile_information`` map (the MCAP metadata record)."""
    return yaml.safe_dump(document['rosbag2_bagfile_information'], sort_keys=False)


def write_metadata(folder: Path, document: dict) -> Path:
    """Write ``folder/metadata.yaml`` atomically (temporary file, then rename)."""
    path = Path(folder) / METADATA_FILE
    tmp = path.with_suffix('.yaml.tmp')
    tmp.write_text(yaml.safe_dump(document, sort_keys=False), 'utf-8')
    tmp.replace(path)
    return path


def read_metadata(folder: Path) -> dict:
    """The ``rosbag2_bagfile_information`` map of ``folder/metadata.yaml``, checked."""
    path = Path(folder) / METADATA_FILE
    try:
        doc = yaml.safe_load(path.read_text('utf-8'))
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise BagFormatError(f'{path}: cannot read metadata ({exc}).') from None
    info = doc.get('rosbag2_bagfile_information') if isinstance(doc, dict) else None
    if not isinstance(info, dict):
        raise BagFormatError(f'{path}: no rosbag2_bagfile_information map, not a rosbag2 bag.')
    storage = info.get('storage_identifier')
    if storage != 'mcap':
        raise BagFormatError(f'{path}: storage {storage!r} is not supported (only mcap).')
    if info.get('compression_mode'):
        raise BagFormatError(
            f'{path}: compression_mode {info["compression_mode"]!r} is not supported '
            '(only storage-level compression inside the .mcap).'
        )
    files = info.get('relative_file_paths')
    if not isinstance(files, list) or not files:
        raise BagFormatError(f'{path}: relative_file_paths is empty.')
    return info
