"""bag_play's ROS-free core: which topics it plays, when it starts, and the pace of a bag's
messages; on a real bag written with the project's BagWriter."""

from __future__ import annotations

import time

import pytest
from fuzzypi_bag.errors import ConfigError, UnknownTypeError
from fuzzypi_bag.msgdefs import complete_definition, installed_typestore
from fuzzypi_bag.play_core import StartWhen, check_settings, paced, played_topics, read_ahead
from fuzzypi_bag.reader import BagReader
from fuzzypi_bag.storage import BagWriter, WriterOptions

STRING = 'std_msgs/msg/String'
STORE = installed_typestore([STRING])
NOT_INSTALLED = 'no_such_pkg/msg/Thing'


@pytest.fixture
def bag(tmp_path):
    """/a (String) at 1 s + 0, 10 and 20 ms, /b at 20 ms; /x, of a type not installed here."""
    writer = BagWriter(tmp_path / 'bag', WriterOptions())
    strings = {
        t: writer.add_topic(t, STRING, complete_definition(STRING), '', []) for t in ['/a', '/b']
    }
    x = writer.add_topic('/x', NOT_INSTALLED, 'int32 value\n', '', [])
    for k in range(3):
        data = bytes(STORE.serialize_cdr(STORE.types[STRING](data=f'm{k}'), STRING))
        writer.write(strings['/a'], 1_000_000_000 + k * 10_000_000, 0, data)
    writer.write(strings['/b'], 1_000_000_000 + 20_000_000, 0, data)
    writer.write(x, 1_000_000_000, 0, b'\x00\x01\x00\x00\x07\x00\x00\x00')
    writer.close()
    with BagReader(tmp_path / 'bag') as reader:
        yield reader


@pytest.mark.parametrize(
    ('path', 'rate', 'offset', 'message'),
    [(None, 1.0, 0.0, 'no bag given'), ('b', 0.0, 0.0, 'rate'), ('b', 1.0, -1.0, 'start_offset')],
)
def test_unusable_settings_are_refused(path, rate, offset, message):
    with pytest.raises(ConfigError, match=message):
        check_settings(path, rate, offset)


def test_every_installed_topic_is_played_and_the_others_left_out(bag):
    classes, skipped = played_topics(bag, [], publish_clock=False, path='BAG')
    assert list(classes) == ['/a', '/b'] and skipped == {'/x': NOT_INSTALLED}
    with pytest.raises(UnknownTypeError, match=r'^BAG: topic /x has type'):
        played_topics(bag, ['/a', '/x'], publish_clock=False, path='BAG')
    with pytest.raises(ConfigError, match=r"no topic\(s\) \['/c'\]"):
        played_topics(bag, ['/c'], publish_clock=False, path='BAG')


def test_the_start_waits_for_every_subscriber_and_for_the_graph_to_settle():
    start = StartWhen(minimum=1, settle=1.0, now=0.0)
    assert not start.ready([(0, 0)], nodes=3, now=0.0)  # no subscriber yet
    assert not start.ready([(1, 2)], nodes=4, now=0.5)  # the graph shows a second one coming
    assert not start.ready([(2, 2)], nodes=4, now=0.6)  # both matched, but only just
    assert not start.ready([(2, 2)], nodes=5, now=1.7)  # a node appeared: settle again
    assert start.ready([(2, 2)], nodes=5, now=2.7)


def test_messages_come_at_their_bag_time_over_the_rate_with_the_clock_before(bag):
    t0 = time.monotonic()
    played = [
        (m.topic, m.log_time, tick) for m, tick in paced(bag, ['/a', '/b'], 0.0, 2.0, [], True)
    ]
    elapsed = time.monotonic() - t0
    base = 1_000_000_000
    assert played == [
        ('/a', base, base),
        ('/a', base + 10_000_000, base + 10_000_000),
        ('/a', base + 20_000_000, base + 20_000_000),
        ('/b', base + 20_000_000, None),  # the same bag time: no second /clock
    ]
    assert elapsed >= 0.010  # 20 ms of bag time at twice the speed
    late = [m.log_time for m, _ in paced(bag, ['/a'], 0.015, 1.0, [], False)]
    assert late == [base + 20_000_000]  # from start_offset on


def test_a_stop_ends_the_read_ahead_while_the_bag_reader_is_waiting():
    """A stop while the reading thread has nothing queued (a slow chunk) ends the iteration; it
    does not wait for the reader's next message."""
    import threading

    stop: list[bool] = []
    release = threading.Event()

    def slow():
        yield 'first'
        release.wait(30.0)  # a chunk that takes long to load
        yield 'second'

    messages = read_ahead(slow(), stop)
    assert next(messages) == 'first'
    threading.Timer(0.2, lambda: stop.append(True)).start()
    t0 = time.monotonic()
    assert list(messages) == []
    assert time.monotonic() - t0 < 5.0
    release.set()
