"""The scene Foxglove draws, in process: every frame against yourdfpy's and the project's forward
kinematics (1e-9), the derived messages decoded by an independent CDR reader (mcap_ros2, from the
schema the scene writes), bad inputs refused and counted, the committed layout current."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import yaml
import yourdfpy
from fuzzypi_common.frames import torso_pitch
from fuzzypi_control.kinematics import ArmKinematics, matrix_from_pose
from fuzzypi_viz.layout import project_layout, text
from fuzzypi_viz.scene import (
    DERIVED,
    EE_POSE,
    EE_TARGET,
    JOINT_STATES,
    TORSO_POSE,
    Scene,
    TFEncoder,
    definition,
    type_hash,
    type_store,
)
from fuzzypi_viz.transforms import FrameTree
from graph import CONFIG, ROOT
from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory

URDF = ROOT / 'urdf' / 'thor_rd.urdf'
# tf2_msgs/msg/TFMessage's type hash as ROS 2 Jazzy's own tf2_msgs reports it over DDS.
UPSTREAM_TF_HASH = 'RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087'


def ros_parameters(name: str) -> dict:
    return yaml.safe_load((CONFIG / name).read_text())['/**']['ros__parameters']


def scene_values(payload_mass: float = 5.0) -> dict:
    values = {**ros_parameters('robot.yaml'), **ros_parameters('sim.yaml')}
    values |= ros_parameters('foxglove.yaml')
    return values | {'payload_mass': payload_mass}


@pytest.fixture(scope='module')
def tree() -> FrameTree:
    return FrameTree.from_urdf_text(URDF.read_text(), world_frame='world', base_link='torso')


def random_pose(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    q = rng.normal(size=4)
    return rng.uniform(-1.0, 1.0, 3) + np.array([0.0, 0.0, 1.0]), q / np.linalg.norm(q)


def world_poses(*frame_sets) -> dict[str, np.ndarray]:
    """Every frame's world pose, composed from parent -> child transforms."""
    return world_poses_from(*frame_sets, root='world')


def world_poses_from(*frame_sets, root: str) -> dict[str, np.ndarray]:
    edges = {}
    for frames in frame_sets:
        for parent, child, t, r in zip(
            frames.parents, frames.children, frames.translations, frames.rotations, strict=True
        ):
            edges[child] = (parent, matrix_from_pose(t, r))
    poses = {root: np.eye(4)}

    def pose(link: str) -> np.ndarray:
        if link not in poses:
            parent, T = edges[link]
            poses[link] = pose(parent) @ T
        return poses[link]

    for link in edges:
        pose(link)
    return poses


def test_every_link_matches_yourdfpys_forward_kinematics(tree):
    urdf = yourdfpy.URDF.load(
        str(URDF), build_scene_graph=True, load_meshes=False, build_collision_scene_graph=False
    )
    names = [j.name for j in tree.movable]
    rng = np.random.default_rng(16)
    for _ in range(20):
        q = rng.uniform(-1.0, 1.0, len(names))
        position, quaternion = random_pose(rng)
        poses = world_poses(tree.frames(names, q, position, quaternion), tree.static_frames())
        assert set(poses) == set(tree.links) | {'world'}  # every link of the robot, once
        urdf.update_cfg(dict(zip(names, q, strict=True)))
        T_world_torso = matrix_from_pose(position, quaternion)
        T_world_pelvis = T_world_torso @ np.linalg.inv(urdf.get_transform('torso', 'pelvis'))
        assert np.abs(poses['torso'] - T_world_torso).max() < 1e-12  # the measured base pose
        for link in tree.links:
            reference = T_world_pelvis @ urdf.get_transform(link, 'pelvis')
            assert np.abs(poses[link] - reference).max() < 1e-9, link


# A tree with what the humanoid lacks: rotated joint origins, continuous and prismatic joints,
# a fixed joint in the middle of a chain, and base_link two joints below the root.
ODD_URDF = """<robot name="odd">
  <link name="root"/><link name="a"/><link name="b"/><link name="c"/><link name="d"/>
  <link name="e"/>
  <joint name="j1" type="revolute"><parent link="root"/><child link="a"/>
    <origin xyz="0.1 0.2 0.3" rpy="0.3 -0.2 0.5"/><axis xyz="0 0.6 0.8"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="j2" type="fixed"><parent link="a"/><child link="b"/>
    <origin xyz="0 0 0.2" rpy="1.5708 0 0.2"/></joint>
  <joint name="j3" type="continuous"><parent link="b"/><child link="c"/>
    <origin xyz="0.05 0 0" rpy="0 0.4 0"/><axis xyz="1 0 0"/></joint>
  <joint name="j4" type="prismatic"><parent link="c"/><child link="d"/>
    <origin xyz="0 0.1 0" rpy="0.1 0.2 0.3"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="j5" type="revolute"><parent link="root"/><child link="e"/>
    <origin xyz="-0.1 0 0" rpy="0 0 -0.7"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
</robot>"""


def test_rotated_origins_and_every_joint_kind_match_yourdfpy(tmp_path):
    (tmp_path / 'odd.urdf').write_text(ODD_URDF)
    urdf = yourdfpy.URDF.load(
        str(tmp_path / 'odd.urdf'),
        build_scene_graph=True,
        load_meshes=False,
        build_collision_scene_graph=False,
    )
    tree = FrameTree.from_urdf_text(ODD_URDF, world_frame='map', base_link='c')
    rng = np.random.default_rng(5)
    for _ in range(20):
        q = dict(zip(['j1', 'j3', 'j4', 'j5'], rng.uniform(-1.0, 1.0, 4), strict=True))
        position, quaternion = random_pose(rng)
        frames = tree.frames(list(q), list(q.values()), position, quaternion)
        edges = dict(zip(frames.children, frames.parents, strict=True))
        assert edges['root'] == 'map'
        poses = world_poses_from(frames, tree.static_frames(), root='map')
        urdf.update_cfg(q)
        T_map_root = matrix_from_pose(position, quaternion) @ np.linalg.inv(
            urdf.get_transform('c', 'root')
        )
        for link in tree.links:
            reference = T_map_root @ urdf.get_transform(link, 'root')
            assert np.abs(poses[link] - reference).max() < 1e-9, link


def test_the_arm_chain_matches_the_projects_forward_kinematics(tree):
    robot = ros_parameters('robot.yaml')
    arm = ArmKinematics.from_urdf(URDF, 'torso', robot['ee_link'], robot['arm_joints'])
    names = [j.name for j in tree.movable]
    rng = np.random.default_rng(7)
    for _ in range(50):
        q = dict(zip(names, rng.uniform(-1.5, 1.5, len(names)), strict=True))
        position, quaternion = random_pose(rng)
        # a driver's order, not the tree's, and a joint the robot does not have
        order = [*reversed(names), 'not_a_joint']
        positions = [q.get(n, 0.0) for n in order]
        poses = world_poses(
            tree.frames(order, positions, position, quaternion), tree.static_frames()
        )
        T = arm.fk_world(
            [q[n] for n in robot['arm_joints']], matrix_from_pose(position, quaternion)
        )
        assert np.abs(poses[robot['ee_link']] - T).max() < 1e-9


def rosbags_tf_message(frames, stamp_ns: int) -> bytes:
    """The same TFMessage built and serialized by rosbags, the reference CDR."""
    store = type_store()
    T = store.types
    sec, nanosec = divmod(stamp_ns, 10**9)
    transforms = [
        T['geometry_msgs/msg/TransformStamped'](
            header=T['std_msgs/msg/Header'](
                stamp=T['builtin_interfaces/msg/Time'](sec=sec, nanosec=nanosec), frame_id=parent
            ),
            child_frame_id=child,
            transform=T['geometry_msgs/msg/Transform'](
                translation=T['geometry_msgs/msg/Vector3'](x=t[0], y=t[1], z=t[2]),
                rotation=T['geometry_msgs/msg/Quaternion'](x=r[0], y=r[1], z=r[2], w=r[3]),
            ),
        )
        for parent, child, t, r in zip(
            frames.parents, frames.children, frames.translations, frames.rotations, strict=True
        )
    ]
    message = T['tf2_msgs/msg/TFMessage'](transforms=transforms)
    return bytes(store.serialize_cdr(message, 'tf2_msgs/msg/TFMessage'))


def test_the_tf_encoder_writes_rosbags_bytes_bit_for_bit(tree):
    odd = FrameTree.from_urdf_text(ODD_URDF, world_frame='map', base_link='c')
    rng = np.random.default_rng(11)
    for frame_tree in (tree, odd):  # frame names of many lengths: every alignment
        names = [j.name for j in frame_tree.movable]
        frames = frame_tree.frames(names, np.zeros(len(names)), (0, 0, 1), (0, 0, 0, 1))
        encoder = TFEncoder(frames.parents, frames.children)
        for _ in range(50):
            q = rng.uniform(-3.0, 3.0, len(names))
            frames = frame_tree.frames(names, q, *random_pose(rng))
            stamp = int(rng.integers(0, 2**40))
            ours = encoder.encode(frames.translations, frames.rotations, stamp)
            assert ours == rosbags_tf_message(frames, stamp)


def test_a_joint_missing_from_the_state_leaves_its_subtree_out(tree):
    names = [j.name for j in tree.movable if j.name != 'waist_yaw']
    frames = tree.frames(names, np.zeros(len(names)), (0, 0, 1), (0, 0, 0, 1))
    # without waist_yaw neither world -> pelvis nor pelvis -> torso can be computed
    assert 'pelvis' not in frames.children and 'torso' not in frames.children
    assert 'r_hand' in frames.children and len(frames.children) == len(names)


def serialize(msgtype: str, **fields):
    store = type_store()
    T = store.types

    def build(typename, values):
        cls = T[typename]
        kwargs = {}
        for name, (kind, spec) in store.fielddefs[typename][1]:
            value = values.get(name)
            if kind.name == 'NAME':  # a nested message
                kwargs[name] = build(spec, value or {})
            else:
                kwargs[name] = value
        return cls(**kwargs)

    return bytes(store.serialize_cdr(build(msgtype, fields), msgtype))


def header(stamp_ns: int, frame: str = 'world') -> dict:
    return {'stamp': {'sec': stamp_ns // 10**9, 'nanosec': stamp_ns % 10**9}, 'frame_id': frame}


def joint_states(stamp_ns: int, names, positions) -> bytes:
    n = len(names)
    return serialize(
        'sensor_msgs/msg/JointState',
        header=header(stamp_ns, ''),
        name=list(names),
        position=np.asarray(positions, float),
        velocity=np.zeros(n),
        effort=np.zeros(n),
    )


def pose_stamped(stamp_ns: int, position, quaternion) -> bytes:
    x, y, z = position
    qx, qy, qz, qw = quaternion
    return serialize(
        'geometry_msgs/msg/PoseStamped',
        header=header(stamp_ns),
        pose={'position': {'x': x, 'y': y, 'z': z}, 'orientation': dict(x=qx, y=qy, z=qz, w=qw)},
    )


def point_stamped(stamp_ns: int, point) -> bytes:
    x, y, z = point
    return serialize(
        'geometry_msgs/msg/PointStamped', header=header(stamp_ns), point={'x': x, 'y': y, 'z': z}
    )


def decoder(msgtype: str):
    """An mcap_ros2 decoder of the schema the scene writes for ``msgtype``."""
    schema = Schema(id=1, name=msgtype, encoding='ros2msg', data=definition(msgtype).encode())
    return DecoderFactory().decoder_for('cdr', schema)


def by_topic(outputs) -> dict:
    out = {}
    for d in outputs:
        out.setdefault(d.topic, []).append(d)
    return out


def test_derived_messages_decode_with_an_independent_reader(tree):
    values = scene_values(payload_mass=5.0)
    scene = Scene.from_values(values)
    names = [j.name for j in tree.movable]
    rng = np.random.default_rng(3)
    q = rng.uniform(-1.0, 1.0, len(names))
    position, quaternion = random_pose(rng)
    stamp = 12 * 4_000_000

    static = by_topic(scene.static(0))
    description = decoder('std_msgs/msg/String')(static['/robot_description'][0].data)
    assert description.data == URDF.read_text()
    tf_static = decoder('tf2_msgs/msg/TFMessage')(static['/tf_static'][0].data)
    assert {(t.header.frame_id, t.child_frame_id) for t in tf_static.transforms} == {
        (j.parent, j.child) for j in tree.fixed
    }

    # the joint state first: nothing until the torso pose of the same stamp
    assert scene.feed(JOINT_STATES, joint_states(stamp, names, q)) == []
    assert scene.feed(TORSO_POSE, pose_stamped(stamp - 4_000_000, position, quaternion)) == []
    out = by_topic(scene.feed(TORSO_POSE, pose_stamped(stamp, position, quaternion)))
    tf = decoder('tf2_msgs/msg/TFMessage')(out['/tf'][0].data)
    expected = tree.frames(names, q, position, quaternion)
    assert [(t.header.frame_id, t.child_frame_id) for t in tf.transforms] == list(
        zip(expected.parents, expected.children, strict=True)
    )
    assert (
        tf.transforms[0].header.frame_id == 'world' and tf.transforms[0].child_frame_id == 'pelvis'
    )
    for t, translation, rotation in zip(
        tf.transforms, expected.translations, expected.rotations, strict=True
    ):
        assert t.header.stamp.sec * 10**9 + t.header.stamp.nanosec == stamp
        tr = t.transform
        assert [tr.translation.x, tr.translation.y, tr.translation.z] == list(translation)
        assert [tr.rotation.x, tr.rotation.y, tr.rotation.z, tr.rotation.w] == list(rotation)
    pitch = decoder('std_msgs/msg/Float64')(out['/viz/torso_pitch'][0].data)
    assert pitch.data == pytest.approx(float(torso_pitch(*quaternion)), abs=1e-15)

    desired, measured = (0.31, -0.27, 0.78), (0.30, -0.26, 0.77)
    assert scene.feed(EE_POSE, pose_stamped(stamp, measured, (0, 0, 0, 1))) == []
    out = by_topic(scene.feed(EE_TARGET, point_stamped(stamp, desired)))
    markers = decoder('visualization_msgs/msg/MarkerArray')(out['/viz/markers'][0].data).markers
    spheres = {m.ns: m for m in markers}
    got = {
        ns: (m.pose.position.x, m.pose.position.y, m.pose.position.z) for ns, m in spheres.items()
    }
    assert got['ee_desired'] == desired and got['ee_measured'] == measured
    payload = spheres['payload']
    assert payload.header.frame_id == values['ee_link'] and payload.frame_locked
    assert got['payload'] == tuple(values['payload_offset'])
    assert payload.scale.x == 2 * values['payload_radius']
    path = decoder('visualization_msgs/msg/MarkerArray')(out['/viz/ee_path'][0].data).markers
    assert [[(p.x, p.y, p.z) for p in m.points] for m in path] == [[desired], [measured]]
    assert scene.rejected == {}


def test_the_path_gets_a_point_every_path_period_and_keeps_at_most_path_points():
    values = scene_values(payload_mass=0.0) | {'path_period': 0.02, 'path_points': 3}
    scene = Scene.from_values(values)
    paths = []
    for k in range(30):  # 4 ms steps: a point every 5 steps
        stamp = k * 4_000_000
        scene.feed(EE_POSE, pose_stamped(stamp, (k, 0, 0), (0, 0, 0, 1)))
        out = by_topic(scene.feed(EE_TARGET, point_stamped(stamp, (k, 1, 0))))
        assert {m.ns for m in decode_markers(out['/viz/markers'][0])} == {
            'ee_desired',
            'ee_measured',
        }  # no payload marker without a payload
        paths += [(k, decode_markers(p)) for p in out.get('/viz/ee_path', [])]
    assert [k for k, _ in paths] == [0, 5, 10, 15, 20, 25]
    assert [p.x for p in paths[-1][1][1].points] == [15, 20, 25]  # the newest 3


def decode_markers(derived):
    return decoder('visualization_msgs/msg/MarkerArray')(derived.data).markers


def test_bad_inputs_are_counted_and_derive_nothing(tree):
    scene = Scene.from_values(scene_values())
    names = [j.name for j in tree.movable]
    q = np.zeros(len(names))
    assert scene.feed(JOINT_STATES, b'\x00\x01\x00\x00garbage') == []
    q_nan = q.copy()
    q_nan[3] = math.nan
    scene.feed(JOINT_STATES, joint_states(0, names, q_nan))
    assert scene.feed(TORSO_POSE, pose_stamped(0, (0, 0, 1), (0, 0, 0, 1))) == []
    scene.feed(JOINT_STATES, joint_states(4_000_000, names, q))
    assert scene.feed(TORSO_POSE, pose_stamped(4_000_000, (0, 0, 1), (0, 0, 0, 0))) == []
    scene.feed(EE_POSE, pose_stamped(0, (math.inf, 0, 0), (0, 0, 0, 1)))
    assert scene.feed(EE_TARGET, point_stamped(0, (0, 0, 0))) == []
    assert scene.feed('/not/an/input', b'') == []
    assert sum(scene.rejected.values()) == 4, scene.rejected
    assert any('cannot decode' in r for r in scene.rejected)
    assert any('not finite' in r for r in scene.rejected)
    assert any('not a rotation' in r for r in scene.rejected)
    # and it goes on: the next good step is derived
    scene.feed(JOINT_STATES, joint_states(8_000_000, names, q))
    assert '/tf' in by_topic(
        scene.feed(TORSO_POSE, pose_stamped(8_000_000, (0, 0, 1), (0, 0, 0, 1)))
    )


def test_unusable_configurations_name_their_key():
    with pytest.raises(Exception, match='payload_radius'):
        Scene.from_values(scene_values() | {'payload_radius': 0.0})
    with pytest.raises(Exception, match='base_link'):
        Scene.from_values(scene_values() | {'base_link': 'no_such_link'})
    with pytest.raises(Exception, match='ee_link'):
        Scene.from_values(scene_values() | {'ee_link': 'no_such_link'})
    with pytest.raises(Exception, match='urdf_path'):
        Scene.from_values(scene_values() | {'urdf_path': 'urdf/no_such.urdf'})
    with pytest.raises(Exception, match='path_period'):
        Scene.from_values({k: v for k, v in scene_values().items() if k != 'path_period'})


def test_derived_types_carry_the_upstream_definitions_and_hashes():
    assert type_hash('tf2_msgs/msg/TFMessage') == UPSTREAM_TF_HASH
    assert definition('tf2_msgs/msg/TFMessage').startswith('geometry_msgs/TransformStamped[] ')
    # an installed type's schema is its .msg file, as the recorder writes every other topic
    assert 'int32 SPHERE=2' in definition('visualization_msgs/msg/MarkerArray')
    assert {t.name: t.latched for t in DERIVED.values()} == {
        '/tf': False,
        '/tf_static': True,
        '/robot_description': True,
        '/viz/markers': False,
        '/viz/ee_path': False,
        '/viz/torso_pitch': False,
    }


def test_the_committed_layout_is_the_generated_one():
    committed = (CONFIG / 'foxglove_layout.json').read_text()
    assert committed == text(project_layout(ROOT)), 'stale: run foxglove_layout'
    layout = json.loads(committed)
    assert set(layout) == {'configById', 'globalVariables', 'userNodes', 'playbackConfig', 'layout'}
