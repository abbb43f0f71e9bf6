"""See the robot, end to end: one graph run with ``--view`` (scripts/run_experiment.sh), a
Foxglove WebSocket client on loopback watching it live, and its bag read back by independent
readers (mcap + mcap_ros2, rosbags): the transforms agree with the project's forward kinematics
(1e-9), the description and the markers are the run's, the layout's paths exist, the server
listens on loopback only."""

from __future__ import annotations

import asyncio
import json
import os
import socket
import struct
import subprocess
import threading
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest
import websockets
import yaml
from fuzzypi_common.frames import torso_pitch
from fuzzypi_control.kinematics import ArmKinematics, matrix_from_pose
from graph import CONFIG, ROOT, RUN_NODE, wait_until
from mcap.reader import make_reader
from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory

pytestmark = [pytest.mark.graph, pytest.mark.slow]
RUN = ROOT / 'scripts' / 'run_experiment.sh'
CASE = 'mass_fuzzy_pi'  # the 5 kg tool: the payload marker is there
DURATION = 2.0  # s of sim time: 500 control steps
STEPS = round(DURATION / 0.004)
SUBPROTOCOLS = ['foxglove.sdk.v1', 'foxglove.websocket.v1']
SCENE_TOPICS = [
    '/tf',
    '/tf_static',
    '/robot_description',
    '/viz/markers',
    '/viz/ee_path',
    '/viz/torso_pitch',
]


def ros_parameters(name: str) -> dict:
    return yaml.safe_load((CONFIG / name).read_text())['/**']['ros__parameters']


def stamp_ns(msg) -> int:
    return msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec


def matrix(t) -> np.ndarray:
    tr = t.transform
    return matrix_from_pose(
        (tr.translation.x, tr.translation.y, tr.translation.z),
        (tr.rotation.x, tr.rotation.y, tr.rotation.z, tr.rotation.w),
    )


def pose_matrix(pose) -> np.ndarray:
    p, o = pose.position, pose.orientation
    return matrix_from_pose((p.x, p.y, p.z), (o.x, o.y, o.z, o.w))


def world_pose(link: str, *tf_messages) -> np.ndarray:
    """The world pose of ``link`` composed from the parent -> child transforms of messages."""
    parent = {}
    for msg in tf_messages:
        for t in msg.transforms:
            parent[t.child_frame_id] = (t.header.frame_id, matrix(t))
    T = np.eye(4)
    while link != 'world':
        link, E = parent[link]
        T = E @ T
    return T


def free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


class LiveClient(threading.Thread):
    """A Foxglove WebSocket client on loopback: connects (retrying until the server is up),
    subscribes to every channel it is told of, and keeps what it receives."""

    def __init__(self, port: int) -> None:
        super().__init__(daemon=True)
        self.port = port
        self.stop = threading.Event()
        self.server_info: dict = {}
        self.channels: dict[int, dict] = {}  # channel id -> advertised channel
        self.subscriptions: dict[int, int] = {}  # our subscription id -> channel id
        self.messages: dict[str, list[tuple[int, bytes]]] = {}  # topic -> (log time, payload)
        self.times: list[int] = []
        self.connections = 0
        self.error: BaseException | None = None

    def run(self) -> None:
        try:
            asyncio.run(self._main())
        except BaseException as exc:  # reported by the test that reads this client
            self.error = exc

    async def _main(self) -> None:
        while not self.stop.is_set():
            try:
                ws = await websockets.connect(
                    f'ws://127.0.0.1:{self.port}', subprotocols=SUBPROTOCOLS, open_timeout=2
                )
            except (OSError, asyncio.TimeoutError, websockets.InvalidHandshake):
                await asyncio.sleep(0.2)
                continue
            self.connections += 1
            async with ws:
                while not self.stop.is_set():
                    try:
                        frame = await asyncio.wait_for(ws.recv(), timeout=0.2)
                    except asyncio.TimeoutError:
                        continue
                    except websockets.ConnectionClosed:
                        break
                    await self._handle(ws, frame)

    async def _handle(self, ws, frame: str | bytes) -> None:
        if isinstance(frame, str):
            message = json.loads(frame)
            if message['op'] == 'serverInfo':
                self.server_info = message
            elif message['op'] == 'advertise':
                subscribe = []
                for channel in message['channels']:
                    self.channels[channel['id']] = channel
                    sub_id = len(self.subscriptions) + 1
                    self.subscriptions[sub_id] = channel['id']
                    subscribe.append({'id': sub_id, 'channelId': channel['id']})
                await ws.send(json.dumps({'op': 'subscribe', 'subscriptions': subscribe}))
            return
        if frame[0] == 0x01:  # message data: subscription id, log time, payload
            sub_id, log_time = struct.unpack_from('<IQ', frame, 1)
            topic = self.channels[self.subscriptions[sub_id]]['topic']
            self.messages.setdefault(topic, []).append((log_time, bytes(frame[13:])))
        elif frame[0] == 0x02:  # time
            self.times.append(struct.unpack_from('<Q', frame, 1)[0])

    def count(self, topic: str) -> int:
        return len(self.messages.get(topic, []))

    def decoded(self, topic: str) -> list:
        channel = next(c for c in self.channels.values() if c['topic'] == topic)
        schema = Schema(
            id=1, name=channel['schemaName'], encoding='ros2msg', data=channel['schema'].encode()
        )
        decode = DecoderFactory().decoder_for('cdr', schema)
        return [decode(payload) for _, payload in self.messages.get(topic, [])]


def listening_sockets(marker: str) -> list[tuple[str, str, int]]:
    """(process, local address, port) of every TCP socket in LISTEN state held by a
    foxglove_bridge process of this test run (found by the run's marker in its environment)."""
    inodes: dict[str, str] = {}
    for proc in Path('/proc').iterdir():
        if not proc.name.isdigit():
            continue
        try:
            environ = (proc / 'environ').read_bytes().split(b'\0')
            cmdline = (proc / 'cmdline').read_bytes()
            if f'FUZZYPI_TEST_RUN={marker}'.encode() not in environ:
                continue
            if b'foxglove_bridge' not in cmdline:
                continue
            for fd in (proc / 'fd').iterdir():
                target = os.readlink(fd)
                if target.startswith('socket:['):
                    inodes[target[8:-1]] = proc.name
        except OSError:
            continue
    found = []
    for table, width in (('/proc/net/tcp', 8), ('/proc/net/tcp6', 32)):
        for line in Path(table).read_text().splitlines()[1:]:
            fields = line.split()
            local, state, inode = fields[1], fields[3], fields[9]
            if state != '0A' or inode not in inodes:  # 0A: LISTEN
                continue
            address, port = local.split(':')
            raw = bytes.fromhex(address)
            if width == 8:
                text = socket.inet_ntop(socket.AF_INET, raw[::-1])
            else:  # four little-endian 32-bit words
                words = b''.join(raw[i : i + 4][::-1] for i in range(0, 16, 4))
                text = socket.inet_ntop(socket.AF_INET6, words)
            found.append((inodes[inode], text, int(port, 16)))
    return found


@dataclass
class ViewedRun:
    bag: Path
    output: str
    returncode: int
    client: LiveClient
    port: int
    listening: list = field(default_factory=list)


@pytest.fixture(scope='module')
def viewed_run(tmp_path_factory) -> ViewedRun:
    """One 2 s run of the 5 kg Fuzzy-PI reach, recorded, with --view and a live client."""
    base = tmp_path_factory.mktemp('foxglove')
    port = free_port()
    client = LiveClient(port)
    client.start()
    proc = subprocess.Popen(
        [
            *(str(RUN), '--only', CASE, '--duration', str(DURATION), '--no-analysis'),
            *('--bags', str(base / 'bags'), '--view', '--view-port', str(port)),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env={**os.environ, 'FUZZYPI_TEST_RUN': str(base)},
    )
    listening = []
    try:
        wait_until(
            lambda: client.count('/tf') >= 25 or proc.poll() is not None,
            180,
            'the live client to receive /tf from the running graph',
        )
        listening = listening_sockets(str(base))  # while the run goes
        out, _ = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
        client.stop.set()
        client.join(10)
    return ViewedRun(base / 'bags' / CASE, out, proc.returncode, client, port, listening)


def read_bag(bag: Path, topics: list[str] | None = None) -> dict[str, list]:
    """Every message of ``topics`` decoded by mcap_ros2 from the bag's own schemas."""
    out: dict[str, list] = {}
    with (bag / f'{bag.name}.mcap').open('rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, message, decoded in reader.iter_decoded_messages(topics=topics):
            out.setdefault(channel.topic, []).append((message.log_time, decoded))
    return out


@pytest.fixture(scope='module')
def bag_messages(viewed_run) -> dict[str, list]:
    assert viewed_run.returncode == 0, viewed_run.output[-3000:]
    return read_bag(viewed_run.bag)


def test_the_bag_holds_the_scene_beside_the_run(viewed_run, bag_messages):
    counts = {topic: len(messages) for topic, messages in bag_messages.items()}
    per_step = ['/tf', '/viz/markers', '/viz/torso_pitch', '/joint_states', '/fuzzy_pi/state']
    assert {t: counts.get(t) for t in per_step} == dict.fromkeys(per_step, STEPS + 1)
    assert counts['/tf_static'] == counts['/robot_description'] == 1
    assert counts['/viz/ee_path'] == STEPS // 25 + 1  # config/foxglove.yaml: every 0.1 s
    with (viewed_run.bag / f'{CASE}.mcap').open('rb') as f:
        summary = make_reader(f).get_summary()
    channels = {c.topic: c for c in summary.channels.values()}
    schemas = {c.topic: summary.schemas[c.schema_id] for c in channels.values()}
    assert schemas['/tf'].name == 'tf2_msgs/msg/TFMessage' and schemas['/tf'].encoding == 'ros2msg'
    # the type hash ROS 2 Jazzy's own tf2_msgs has, so rosbag2 plays /tf to real tf2 listeners
    assert channels['/tf'].metadata['topic_type_hash'] == (
        'RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087'
    )
    for latched in ('/tf_static', '/robot_description'):
        assert 'durability: transient_local' in channels[latched].metadata['offered_qos_profiles']
    metadata = yaml.safe_load((viewed_run.bag / 'metadata.yaml').read_text())
    info = metadata['rosbag2_bagfile_information']
    assert not [k for k in info.get('custom_data') or {} if k.startswith('scene_rejected')]


def test_bag_transforms_agree_with_the_projects_forward_kinematics(bag_messages):
    robot = ros_parameters('robot.yaml')
    arm = ArmKinematics.from_urdf(
        ROOT / robot['urdf_path'], robot['base_link'], robot['ee_link'], robot['arm_joints']
    )
    by_stamp = {
        topic: {
            stamp_ns(m if topic != '/tf' else m.transforms[0]): m for _, m in bag_messages[topic]
        }
        for topic in ('/tf', '/joint_states', '/torso/pose', '/ee/pose')
    }
    ((_, static),) = bag_messages['/tf_static']
    links = {t.child_frame_id for _, m in bag_messages['/tf'][:1] for t in m.transforms}
    links |= {t.child_frame_id for t in static.transforms}
    assert len(links) == 31  # every link of urdf/thor_rd.urdf, pelvis included
    assert sorted(by_stamp['/tf']) == sorted(by_stamp['/joint_states'])  # one per step
    sampled = sorted(by_stamp['/tf'])[:: STEPS // 10]
    for stamp in sampled:
        tf = by_stamp['/tf'][stamp]
        joints = by_stamp['/joint_states'][stamp]
        position = dict(zip(joints.name, joints.position, strict=True))
        T_world_torso = pose_matrix(by_stamp['/torso/pose'][stamp].pose)
        expected = arm.fk_world([position[n] for n in robot['arm_joints']], T_world_torso)
        assert np.abs(world_pose(robot['ee_link'], tf, static) - expected).max() < 1e-9
        assert np.abs(world_pose(robot['base_link'], tf, static) - T_world_torso).max() < 1e-9
        ee = by_stamp['/ee/pose'][stamp].pose.position  # ik_node's, over DDS
        ee_tf = world_pose(robot['ee_link'], tf, static)[:3, 3]
        assert np.abs(ee_tf - [ee.x, ee.y, ee.z]).max() < 1e-9


def test_bag_description_markers_and_pitch_are_the_runs(bag_messages):
    ((_, description),) = bag_messages['/robot_description']
    assert description.data == (ROOT / ros_parameters('robot.yaml')['urdf_path']).read_text()
    targets = {stamp_ns(m): m.point for _, m in bag_messages['/ee/target']}
    poses = {stamp_ns(m): m.pose.position for _, m in bag_messages['/ee/pose']}
    sim = ros_parameters('sim.yaml')
    for _, msg in bag_messages['/viz/markers'][:: STEPS // 10]:
        markers = {m.ns: m for m in msg.markers}
        stamp = stamp_ns(markers['ee_desired'])
        got = {ns: m.pose.position for ns, m in markers.items()}
        for ns, expected in (('ee_desired', targets[stamp]), ('ee_measured', poses[stamp])):
            assert (got[ns].x, got[ns].y, got[ns].z) == (expected.x, expected.y, expected.z)
        payload = markers['payload']  # the 5 kg tool, where the sim holds it
        assert payload.frame_locked and payload.header.frame_id == 'r_tool_flange'
        assert [got['payload'].x, got['payload'].y, got['payload'].z] == sim['payload_offset']
        assert payload.scale.x == 2 * sim['payload_radius']
    _, last_path = bag_messages['/viz/ee_path'][-1]
    assert [len(m.points) for m in last_path.markers] == [STEPS // 25 + 1] * 2
    torso = {stamp_ns(m): m.pose.orientation for _, m in bag_messages['/torso/pose']}
    pitches = [m.data for _, m in bag_messages['/viz/torso_pitch']]
    expected = [float(torso_pitch(o.x, o.y, o.z, o.w)) for _, o in sorted(torso.items())]
    assert pitches == expected


def test_the_bag_stays_readable_by_rosbags_and_the_analysis(viewed_run):
    from fuzzypi_experiments.runs import load_run
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.EMPTY)
    with Reader(viewed_run.bag) as reader:
        from rosbags.typesys import get_types_from_msg

        for connection in reader.connections:
            store.register(get_types_from_msg(connection.msgdef.data, connection.msgtype))
        tf = [c for c in reader.connections if c.topic == '/tf']
        first = next(reader.messages(connections=tf))
        message = store.deserialize_cdr(first[2], 'tf2_msgs/msg/TFMessage')
        assert message.transforms[0].child_frame_id == 'pelvis'
    run = load_run(viewed_run.bag)  # the analysis reads the same bag as before
    assert len(run.t) == STEPS + 1


def resolve(message, path: str):
    """Follow a Foxglove message path (``.a.b[2].c``) into a decoded message."""
    value = message
    for part in path.strip('.').split('.'):
        name, _, index = part.partition('[')
        value = getattr(value, name)
        if index:
            value = value[int(index.rstrip(']'))]
    return value


def test_every_path_of_the_layout_exists_in_the_bag(bag_messages):
    layout = json.loads((CONFIG / 'foxglove_layout.json').read_text())
    first = {topic: messages[0][1] for topic, messages in bag_messages.items()}
    frames = {t.child_frame_id for t in first['/tf'].transforms} | {'world'}
    frames |= {t.child_frame_id for t in first['/tf_static'].transforms}
    plotted = 0
    for panel, config in layout['configById'].items():
        for series in config.get('paths', []):  # Plot panels
            topic = max((t for t in first if series['value'].startswith(t + '.')), key=len)
            value = resolve(first[topic], series['value'][len(topic) :])
            assert isinstance(value, (int, float)), (panel, series['value'])
            plotted += 1
        if 'topicPath' in config:  # Raw Messages
            assert config['topicPath'] in first, panel
    assert plotted >= 13  # X, Y, Z desired/measured, the gains of X and Z, momentum, pitch
    three_d = layout['configById']['3D!robot']
    assert set(three_d['topics']) <= set(first)
    assert three_d['layers']['robot']['topic'] == '/robot_description'
    assert three_d['followTf'] in frames
    assert {key.removeprefix('frame:') for key in three_d['transforms']} <= frames


def test_the_live_server_streams_the_running_graph(viewed_run):
    client = viewed_run.client
    assert client.error is None, client.error
    assert client.connections >= 1
    assert 'time' in client.server_info.get('capabilities', [])  # sim time, as in the bag
    advertised = {c['topic']: c for c in client.channels.values()}
    for topic, msgtype in [
        ('/tf', 'tf2_msgs/msg/TFMessage'),
        ('/tf_static', 'tf2_msgs/msg/TFMessage'),
        ('/robot_description', 'std_msgs/msg/String'),
        ('/viz/markers', 'visualization_msgs/msg/MarkerArray'),
        ('/joint_states', 'sensor_msgs/msg/JointState'),
        ('/fuzzy_pi/state', 'fuzzypi_msgs/msg/FuzzyPIState'),
        ('/clock', 'rosgraph_msgs/msg/Clock'),
    ]:
        channel = advertised[topic]
        assert (channel['schemaName'], channel['encoding'], channel['schemaEncoding']) == (
            msgtype,
            'cdr',
            'ros2msg',
        )
    assert set(SCENE_TOPICS) <= set(advertised)
    for topic in ('/tf', '/joint_states', '/fuzzy_pi/state', '/viz/markers', '/viz/torso_pitch'):
        assert client.count(topic) >= 25, (topic, client.count(topic))
    # latched: sent again to this client when it subscribed
    assert client.count('/robot_description') >= 1 and client.count('/tf_static') >= 1
    (description, *_) = client.decoded('/robot_description')
    assert '<robot name="thor_rd">' in description.data
    assert client.times == sorted(client.times) and client.times[-1] > 0.1 * 10**9
    # every message is logged at the sim time of its step
    for log_time, _ in client.messages['/fuzzy_pi/state']:
        assert log_time % 4_000_000 == 0


def test_live_transforms_match_the_live_end_effector(viewed_run):
    client = viewed_run.client
    tfs = {stamp_ns(m.transforms[0]): m for m in client.decoded('/tf')}
    ee = {stamp_ns(m): m.pose.position for m in client.decoded('/ee/pose')}
    (static, *_) = client.decoded('/tf_static')
    common = sorted(tfs.keys() & ee.keys())
    assert len(common) >= 20
    for stamp in common[:: max(1, len(common) // 10)]:
        p = world_pose('r_tool_flange', tfs[stamp], static)[:3, 3]
        assert np.abs(p - [ee[stamp].x, ee[stamp].y, ee[stamp].z]).max() < 1e-9


def test_the_live_server_listens_on_loopback_only(viewed_run):
    assert viewed_run.listening, 'no listening socket of foxglove_bridge found'
    assert {(address, port) for _, address, port in viewed_run.listening} == {
        ('127.0.0.1', viewed_run.port)
    }


def test_the_bridge_refuses_what_it_cannot_use(tmp_path):
    base = [str(RUN_NODE), 'fuzzypi_viz', 'foxglove_bridge', '--ros-args']
    base += [
        a
        for f in ('robot.yaml', 'sim.yaml', 'foxglove.yaml')
        for a in ('--params-file', str(CONFIG / f))
    ]
    result = subprocess.run(
        [*base, '-p', 'foxglove_bridge:address:=localhost'],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 2, result.stdout + result.stderr
    assert 'address: expected an IP address' in result.stderr
    with socket.socket() as busy:
        busy.bind(('127.0.0.1', 0))
        busy.listen()
        port = busy.getsockname()[1]
        result = subprocess.run(
            [*base, '-p', f'foxglove_bridge:port:={port}'],
            capture_output=True,
            text=True,
            timeout=60,
        )
    assert result.returncode == 2, result.stdout + result.stderr
    assert f'cannot listen on 127.0.0.1:{port}' in result.stderr
