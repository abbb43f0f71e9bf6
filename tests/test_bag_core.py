"""The ROS-free core of fuzzypi_bag: definitions, writer, reader, metadata, recovery."""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pytest
import yaml
from bag_synth import Payloads
from fuzzypi_bag import recover as recover_cli
from fuzzypi_bag.errors import BagError, BagFormatError, ConfigError, DefinitionError
from fuzzypi_bag.metadata import duration_map
from fuzzypi_bag.msgdefs import SEPARATOR, complete_definition, compose_definition
from fuzzypi_bag.reader import BagReader
from fuzzypi_bag.storage import BagWriter, WriterOptions
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader
from mcap.records import Chunk
from mcap.records import Message as McapMessage
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.writer import Writer
from mcap_ros2.decoder import DecoderFactory
from rosbags.rosbag2 import Reader as RosbagsReader

STATE = 'fuzzypi_msgs/msg/FuzzyPIState'
QOS = {
    'history': 'keep_last', 'depth': 10, 'reliability': 'reliable', 'durability': 'volatile',
    'deadline': duration_map(2**63 - 1), 'lifespan': duration_map(2**63 - 1),
    'liveliness': 'automatic', 'liveliness_lease_duration': duration_map(2**63 - 1),
    'avoid_ros_namespace_conventions': False,
}  # fmt: skip
TOPICS = {
    '/joint_states': 'sensor_msgs/msg/JointState',
    '/ee/pose': 'geometry_msgs/msg/PoseStamped',
    '/fuzzy_pi/state': STATE,
}


def messages_in_chunks(mcap, n: int) -> int:
    """Messages in the first ``n`` chunks, counted by the mcap library's stream reader."""
    with mcap.open('rb') as f:
        chunks = [r for r in StreamReader(f, emit_chunks=True).records if isinstance(r, Chunk)]
    return sum(isinstance(r, McapMessage) for c in chunks[:n] for r in breakup_chunk(c))


def write_bag(folder, steps=200, **options):
    """A bag of the synthetic payloads; returns {topic: [payload, ...]}."""
    payloads = Payloads(31)
    writer = BagWriter(folder, WriterOptions(**options))
    store = payloads.ts
    channels = {
        t: writer.add_topic(t, m, complete_definition(m), store.hash_rihs01(m), [QOS])
        for t, m in TOPICS.items()
    }
    sent: dict[str, list[bytes]] = {t: [] for t in TOPICS}
    for k in range(1, steps + 1):
        for t, ch in channels.items():
            data = payloads.build(t, k, k * 4_000_000)
            writer.write(ch, k * 4_000_000, 10**18 + k, data)
            sent[t].append(data)
    writer.close()
    return sent


def test_definition_is_rosbag2_ros2msg_text():
    text = complete_definition(STATE)
    own = text.split(f'\n{SEPARATOR}\n')[0]
    assert own.startswith('# State of the Fuzzy-PI end-effector controller')
    sections = [s.split('\n', 1)[0] for s in text.split(f'{SEPARATOR}\n')[1:]]
    assert sections == [
        'MSG: fuzzypi_msgs/FuzzyPIAxis',
        'MSG: std_msgs/Header',
        'MSG: builtin_interfaces/Time',
    ]


def test_compose_lists_each_dependency_once_depth_first_sorted():
    texts = {
        'p/msg/A': 'C c\nB b  # comment\nuint8 K=1\n',
        'p/msg/B': 'q/D d\nstring[<=3] s\n',
        'p/msg/C': 'q/D[] ds\n',
        'q/msg/D': 'float64 x\n',
    }
    text = compose_definition(
        'p/msg/A', lambda t: texts[t.replace('/msg/', '/').replace('/', '/msg/')]
    )
    heads = [line for line in text.splitlines() if line.startswith('MSG: ')]
    assert heads == ['MSG: p/B', 'MSG: q/D', 'MSG: p/C']


def test_missing_definition_names_the_type():
    with pytest.raises(DefinitionError, match='no_such_pkg'):
        complete_definition('no_such_pkg/msg/Nope')
    with pytest.raises(DefinitionError, match='not a message type name'):
        complete_definition('JointState')


@pytest.mark.parametrize('compression', ['none', 'zstd'])
def test_three_independent_readers_agree(tmp_path, compression):
    folder = tmp_path / 'bag'
    sent = write_bag(folder, compression=compression, chunk_size=8192)
    with BagReader(folder) as bag:
        assert bag.compression == compression and bag.chunk_count > 10
        assert {t: i.count for t, i in bag.topics.items()} == dict.fromkeys(TOPICS, 200)
        for t in TOPICS:
            assert [m.data for m in bag.raw([t])] == sent[t]
            # The stored definition reproduces the type hash rclpy reports for the type.
            assert bag.typestore.hash_rihs01(TOPICS[t]) == bag.topics[t].type_hash
    with RosbagsReader(folder) as rb:
        got = {c.topic: [bytes(d) for _, _, d in rb.messages([c])] for c in rb.connections}
        assert got == sent
        assert rb.connections[0].ext.offered_qos_profiles[0].depth == 10
    # Foxglove's ROS 2 decoder parses our schemas; CRCs of every chunk are checked.
    with (folder / 'bag.mcap').open('rb') as f:
        reader = make_reader(f, validate_crcs=True, decoder_factories=[DecoderFactory()])
        states = [m for _, c, _, m in reader.iter_decoded_messages(topics=['/fuzzy_pi/state'])]
    assert len(states) == 200 and states[-1].axes[2].name == 'z'
    assert list(states[-1].set_names) == ['NL', 'NS', 'ZO', 'PS', 'PL']


def test_metadata_yaml_has_rosbag2_v9_layout(tmp_path):
    write_bag(tmp_path / 'bag', steps=10)
    doc = yaml.safe_load((tmp_path / 'bag' / 'metadata.yaml').read_text())
    info = doc['rosbag2_bagfile_information']
    assert info['version'] == 9 and info['storage_identifier'] == 'mcap'
    assert info['relative_file_paths'] == ['bag.mcap']
    assert info['message_count'] == 30
    assert info['starting_time'] == {'nanoseconds_since_epoch': 4_000_000}
    assert info['duration'] == {'nanoseconds': 36_000_000}
    topic = info['topics_with_message_count'][0]
    assert topic['message_count'] == 10
    meta = topic['topic_metadata']
    assert meta['serialization_format'] == 'cdr'
    assert meta['type_description_hash'].startswith('RIHS01_')
    assert meta['offered_qos_profiles'] == [QOS]
    assert QOS['deadline'] == {'sec': 9223372036, 'nsec': 854775807}


def test_arrays_pulls_fields_into_numpy(tmp_path):
    write_bag(tmp_path / 'bag', steps=50)
    with BagReader(tmp_path / 'bag') as bag:
        a = bag.arrays('/ee/pose', {'t': 'header.stamp', 'z': 'pose.position.z'})
        np.testing.assert_allclose(a['t'], np.arange(1, 51) * 0.004)
        np.testing.assert_allclose(a['z'], 1.0 + 0.01 * np.arange(1, 51))
        assert a['log_time'].dtype == np.int64 and a['log_time'][0] == 4_000_000
        s = bag.arrays('/fuzzy_pi/state', ['axes[1].kp', 'axes[0].rule_strength'])
        assert s['axes[0].rule_strength'].shape == (50, 25)
        j = bag.arrays('/joint_states', ['position'])
        assert j['position'].shape == (50, 31)
        with pytest.raises(DefinitionError, match='no field'):
            bag.arrays('/ee/pose', ['pose.nothing'])


def test_bad_options_and_foreign_files_are_refused(tmp_path):
    with pytest.raises(ConfigError, match='compression'):
        WriterOptions(compression='lz5')
    with pytest.raises(ConfigError, match='chunk_size'):
        WriterOptions(chunk_size=10)
    (tmp_path / 'exists').mkdir()
    with pytest.raises(ConfigError, match='exists already'):
        BagWriter(tmp_path / 'exists')
    foreign = tmp_path / 'foreign.mcap'
    with foreign.open('wb') as f:
        w = Writer(f)
        w.start(profile='', library='test')
        sid = w.register_schema('x', 'jsonschema', b'{}')
        w.add_message(w.register_channel('/x', 'json', sid), 1, b'{}', 1)
        w.finish()
    with pytest.raises(BagFormatError, match='profile'):
        BagReader(foreign)
    write_bag(tmp_path / 'sq', steps=1)
    meta = tmp_path / 'sq' / 'metadata.yaml'
    meta.write_text(
        meta.read_text().replace('storage_identifier: mcap', 'storage_identifier: sqlite3')
    )
    with pytest.raises(BagFormatError, match="storage 'sqlite3'"):
        BagReader(tmp_path / 'sq')
    with pytest.raises(BagFormatError, match='does not exist'):
        BagReader(tmp_path / 'nothing')


@pytest.mark.parametrize('cut', [0.1, 0.37, 0.5, 0.93, 0.999])
def test_recover_keeps_every_complete_chunk(tmp_path, cut, capsys):
    sent = write_bag(tmp_path / 'bag', steps=300, chunk_size=16384)
    mcap = tmp_path / 'bag' / 'bag.mcap'
    with mcap.open('rb') as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    size = mcap.stat().st_size
    shutil.copy(mcap, tmp_path / 'orig.mcap')
    cut_at = int(size * cut)
    mcap.write_bytes(mcap.read_bytes()[:cut_at])
    (tmp_path / 'bag' / 'metadata.yaml').unlink()
    complete = [c for c in chunks if c.chunk_start_offset + c.chunk_length <= cut_at]
    expected = messages_in_chunks(tmp_path / 'orig.mcap', len(complete))
    assert recover_cli.main([str(tmp_path / 'bag')]) == 0
    assert 'messages into' in capsys.readouterr().out
    assert (tmp_path / 'bag' / 'bag.mcap.damaged').stat().st_size == cut_at
    with BagReader(tmp_path / 'bag') as bag:
        total = 0
        for t in TOPICS:
            got = [m.data for m in bag.raw([t])]
            assert got == sent[t][: len(got)]  # an exact prefix
            total += len(got)
        # every message of every complete chunk, nothing of the cut one
        assert bag.message_count == total == expected
    with mcap.open('rb') as f:
        assert make_reader(f, validate_crcs=True).get_summary() is not None


def test_recover_stops_at_a_chunk_that_fails_its_crc(tmp_path, capsys):
    sent = write_bag(tmp_path / 'bag', steps=300, chunk_size=16384)
    mcap = tmp_path / 'bag' / 'bag.mcap'
    with mcap.open('rb') as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    raw = bytearray(mcap.read_bytes())
    bad = chunks[3]
    raw[bad.chunk_start_offset + bad.chunk_length - 50] ^= 0xFF  # inside chunk 4's data
    mcap.write_bytes(bytes(raw))
    out = tmp_path / 'fixed'
    assert recover_cli.main([str(mcap), '-o', str(out)]) == 0
    assert 'CRC' in capsys.readouterr().out
    with BagReader(out) as bag:
        for t in TOPICS:
            got = [m.data for m in bag.raw([t])]
            assert got == sent[t][: len(got)]
        assert bag.message_count == messages_in_chunks(mcap, 3)


def test_recover_refuses_a_file_that_is_not_mcap(tmp_path, capsys):
    junk = tmp_path / 'junk.mcap'
    junk.write_bytes(b'not an mcap file at all' * 10)
    assert recover_cli.main([str(junk)]) == 1
    assert 'not an MCAP file' in capsys.readouterr().err
    shutil.rmtree(tmp_path / 'junk_recovered', ignore_errors=True)


def test_a_type_defined_only_in_the_bag_is_read_and_listed(tmp_path, capsys):
    """The reader needs no ROS install: types are decoded from the bag's own definitions."""
    from fuzzypi_bag import info as info_cli
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    ghost = 'ghost_msgs/msg/Ghost'
    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg('float64 x\nstring name\n', ghost))
    writer = BagWriter(tmp_path / 'g')
    ch = writer.add_topic('/ghost', ghost, 'float64 x\nstring name\n', '', [QOS])
    for i in range(3):
        msg = store.types[ghost](x=float(i), name=f'g{i}')
        writer.write(ch, i + 1, i + 1, bytes(store.serialize_cdr(msg, ghost)))
    writer.close()
    with BagReader(tmp_path / 'g') as bag:
        assert [m.msg.name for m in bag.messages('/ghost')] == ['g0', 'g1', 'g2']
        np.testing.assert_array_equal(bag.arrays('/ghost', ['x'])['x'], [0.0, 1.0, 2.0])
    assert info_cli.main([str(tmp_path / 'g')]) == 0
    assert 'Topic: /ghost | Type: ghost_msgs/msg/Ghost | Count: 3 |' in capsys.readouterr().out


@pytest.fixture(scope='module')
def small_bag(tmp_path_factory):
    folder = tmp_path_factory.mktemp('small') / 'bag'
    sent = write_bag(folder, steps=60, chunk_size=4096, compression='zstd')
    return Small(folder, (folder / 'bag.mcap').read_bytes(), sent)


class Small(NamedTuple):
    folder: Path
    data: bytes
    sent: dict

    def __repr__(self) -> str:  # keep hypothesis reports short
        return f'Small({self.folder})'


@settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(cut=st.floats(0.0, 1.0))
def test_recover_gives_an_exact_prefix_wherever_the_file_ends(small_bag, tmp_path, cut):
    _, data, sent = small_bag
    case = Path(tempfile.mkdtemp(dir=tmp_path))  # tmp_path is shared by the examples
    src = case / 'x.mcap'
    src.write_bytes(data[: int(len(data) * cut)])
    code = recover_cli.main([str(src), '-o', str(case / 'out')])
    if len(data) * cut < 8:  # not even the magic: refused, not a crash
        assert code == 1
        return
    assert code == 0
    with BagReader(case / 'out') as bag:
        for t in TOPICS:
            got = [m.data for m in bag.raw([t])] if t in bag.topics else []
            assert got == sent[t][: len(got)]


@settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(pos=st.floats(0.0, 0.9999), value=st.integers(0, 255))
@example(pos=0.6947690610376133, value=128)  # a chunk length of 2**63 + ...: OverflowError once
def test_a_damaged_byte_gives_a_bag_error_never_a_crash(small_bag, tmp_path, pos, value):
    _, data, _ = small_bag
    raw = bytearray(data)
    raw[int(len(raw) * pos)] = value
    path = tmp_path / 'damaged.mcap'
    path.write_bytes(bytes(raw))
    try:
        with BagReader(path) as bag:
            for t in bag.topics:
                for _ in bag.messages(t):
                    pass
    except BagError:
        pass  # refused with a reason: fine
