"""foxglove_bridge's ROS-free core: its parameters, which topics it forwards, the log time of a
message on sim time, and the latched messages sent again to a late client; with foxglove-sdk's
own server (loopback, any free port) and its MCAP sink, read back with the mcap library."""

from __future__ import annotations

import foxglove
import pytest
from fuzzypi_bag.msgdefs import complete_definition, installed_typestore
from fuzzypi_common.stamps import split_ns
from fuzzypi_viz.bridge_core import BridgeParameters, Forwarding, ahead_topics
from fuzzypi_viz.errors import VizConfigError
from mcap.reader import make_reader

STRING = 'std_msgs/msg/String'
CLOCK = 'rosgraph_msgs/msg/Clock'
STORE = installed_typestore([STRING, CLOCK])


def clock(ns: int) -> bytes:
    sec, nanosec = split_ns(ns)
    time = STORE.types['builtin_interfaces/msg/Time'](sec=sec, nanosec=nanosec)
    return bytes(STORE.serialize_cdr(STORE.types[CLOCK](clock=time), CLOCK))


@pytest.mark.parametrize(
    ('values', 'message'),
    [({'address': 'localhost'}, 'address: expected an IP address'), ({'port': 70000}, 'port')],
)
def test_parameters_refuse_what_the_server_cannot_use(values, message):
    with pytest.raises(ValueError, match=message):
        BridgeParameters(**values)


def test_an_uninstalled_type_ahead_is_refused_naming_topic_types():
    params = BridgeParameters(topic_types=('/x:no_such_pkg/msg/Thing',))
    with pytest.raises(VizConfigError, match=r'^topic_types: .*not installed'):
        ahead_topics(params)
    ahead = ahead_topics(BridgeParameters(topic_types=(f'/p:{STRING}:transient_local',)))
    assert ahead['/p'].latched and ahead['/p'].schema == complete_definition(STRING)


def test_forwarded_topics_leave_out_the_clock_the_excluded_and_the_skipped():
    forwarding = Forwarding(BridgeParameters(), scene=None, sim_time=False)
    assert forwarding.forwards('/joint_states')
    assert not forwarding.forwards('/clock') and not forwarding.forwards('/rosout')
    forwarding.skip('/joint_states')
    assert not forwarding.forwards('/joint_states')


def test_on_sim_time_messages_are_logged_at_the_clock_and_latched_ones_resent(tmp_path):
    sink = foxglove.open_mcap(tmp_path / 'seen.mcap')
    forwarding = Forwarding(BridgeParameters(port=0), scene=None, sim_time=True)
    try:
        where = forwarding.start_server()
        assert where.startswith('ws://127.0.0.1:') and not where.endswith(':0')
        forwarding.channel('/config', STRING, complete_definition(STRING))
        forwarding.channel('/state', STRING, complete_definition(STRING))
        forwarding.on_clock(8_000_000, clock(8_000_000))
        latched = bytes(STORE.serialize_cdr(STORE.types[STRING](data='latched'), STRING))
        forwarding.forwarder('/config', latched=True)(latched)
        forwarding.on_clock(12_000_000, clock(12_000_000))
        forwarding.forwarder('/state', latched=False)(b'\x00\x01\x00\x00\x01\x00\x00\x00\x00')
        forwarding.subscribed.topics.extend(['/config', '/state'])  # two clients subscribed
        forwarding.resend()
        forwarding.resend()  # nothing new subscribed: nothing sent again
    finally:
        forwarding.stop()
        sink.close()
    with (tmp_path / 'seen.mcap').open('rb') as f:
        seen = [
            (c.topic, m.log_time, m.data)
            for _, c, m in make_reader(f).iter_messages(log_time_order=False)
        ]
    assert [(t, log) for t, log, _ in seen] == [
        ('/clock', 8_000_000),
        ('/config', 8_000_000),
        ('/clock', 12_000_000),
        ('/state', 12_000_000),
        ('/config', 8_000_000),  # resent as it was, at its own log time
    ]
    assert seen[1][2] == seen[4][2] == latched
