"""fuzzypi_sim.messages: the bytes sim_node publishes for each state topic read back, with
the middleware's own deserialization (rclpy's), as the message they stand for, every float to
the bit. (Byte for byte they differ from rclpy's serialization only where CDR pads: Fast CDR
leaves its padding unwritten, whatever the buffer held.)"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from fuzzypi_common.stamps import set_stamp
from fuzzypi_sim.messages import (
    JointStateCdr,
    StampedCdr,
    clock_cdr,
    imu_cdr,
    momentum_cdr,
    pose_cdr,
    support_cdr,
    twist_cdr,
)
from fuzzypi_sim.state import WorldState
from geometry_msgs.msg import (
    Point32,
    PointStamped,
    PolygonStamped,
    PoseStamped,
    TwistStamped,
    Vector3Stamped,
)
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState

STAMPS = [0, 4_000_000, 1_999_999_999, 10_000_000_000, 123_456_789_012]


def state(names: tuple[str, ...], seed: int = 0) -> WorldState:
    """A WorldState with random values in every field the encoders read."""
    rng = np.random.default_rng(seed)
    n = len(names)
    values = {
        'joint_names': names,
        'positions': rng.normal(size=n),
        'velocities': rng.normal(size=n),
        'efforts': rng.normal(size=n) * 100,
        'torso_position': rng.normal(size=3),
        'torso_orientation': rng.normal(size=4),
        'angular_momentum': rng.normal(size=3),
    }
    fields = {f.name: f for f in dataclasses.fields(WorldState)}
    for name, f in fields.items():  # the rest: what the encoders never read
        if name not in values and f.default is dataclasses.MISSING:
            values[name] = None
    return WorldState(**{k: v for k, v in values.items() if k in fields})


@pytest.mark.parametrize('stamp', STAMPS)
def test_clock_bytes_are_rclpys(stamp):
    msg = Clock()
    set_stamp(msg.clock, stamp)
    assert clock_cdr(stamp) == serialize_message(msg)  # no padding in a Clock


@pytest.mark.parametrize('frame', ['world', 'map', 'w', 'odom_1', ''])
@pytest.mark.parametrize('stamp', STAMPS)
def test_pose_and_momentum_bytes_read_back_as_the_message_for_any_frame_length(frame, stamp):
    s = state(('a',), seed=stamp % 7)
    pose = PoseStamped()
    set_stamp(pose.header.stamp, stamp)
    pose.header.frame_id = frame
    p, o = pose.pose.position, pose.pose.orientation
    p.x, p.y, p.z = map(float, s.torso_position)
    o.x, o.y, o.z, o.w = map(float, s.torso_orientation)
    momentum = Vector3Stamped()
    momentum.header = pose.header
    v = momentum.vector
    v.x, v.y, v.z = map(float, s.angular_momentum)
    header = StampedCdr(frame, 8)
    assert deserialize_message(pose_cdr(header, stamp, s), PoseStamped) == pose
    assert deserialize_message(momentum_cdr(header, stamp, s), Vector3Stamped) == momentum


@pytest.mark.parametrize(
    'names',
    [
        tuple(f'joint_{i}' for i in range(31)),
        ('a', 'bb', 'ccc', 'dddd', 'eeeee'),  # every string length modulo 4
        ('only',),
        (),
    ],
)
def test_joint_state_bytes_read_back_as_the_message(names):
    s = state(names, seed=len(names))
    msg = JointState()
    set_stamp(msg.header.stamp, 4_000_000)
    msg.name = list(names)
    msg.position, msg.velocity, msg.effort = (
        s.positions.tolist(),
        s.velocities.tolist(),
        s.efforts.tolist(),
    )
    assert deserialize_message(JointStateCdr(names)(4_000_000, s), JointState) == msg


def test_a_joint_state_whose_arrays_do_not_match_its_names_is_refused():
    s = state(('a', 'b'))
    with pytest.raises(ValueError, match=r'3 names with arrays of \[\(2,\)'):
        JointStateCdr(('a', 'b', 'c'))(0, s)


def reference_messages(s: WorldState, stamp: int, base_link: str, world: str) -> dict:
    """The Imu, TwistStamped, PointStamped and PolygonStamped of a state as message objects,
    field by field (what the driver published before it serialized them itself)."""
    imu = Imu()
    set_stamp(imu.header.stamp, stamp)
    imu.header.frame_id = base_link
    o, w, a = imu.orientation, imu.angular_velocity, imu.linear_acceleration
    o.x, o.y, o.z, o.w = map(float, s.torso_orientation)
    w.x, w.y, w.z = map(float, s.imu_angular_velocity)
    a.x, a.y, a.z = map(float, s.imu_linear_acceleration)
    twist = TwistStamped()
    twist.header.stamp, twist.header.frame_id = imu.header.stamp, world
    (linear, angular) = s.torso_twist
    t = twist.twist
    t.linear.x, t.linear.y, t.linear.z = map(float, linear)
    t.angular.x, t.angular.y, t.angular.z = map(float, angular)
    cop = PointStamped()
    cop.header = twist.header
    cop.point.x, cop.point.y, cop.point.z = map(float, s.cop)
    polygon = PolygonStamped()
    polygon.header = twist.header
    polygon.polygon.points = [Point32(x=float(x), y=float(y), z=0.0) for x, y in s.support_polygon]
    return {Imu: imu, TwistStamped: twist, PointStamped: cop, PolygonStamped: polygon}


@pytest.mark.parametrize('corners', [0, 3, 4, 7])
@pytest.mark.parametrize('frames', [('pelvis', 'world'), ('imu_link', 'w'), ('', 'odom_1')])
@pytest.mark.parametrize('stamp', STAMPS)
def test_imu_twist_and_support_bytes_read_back_as_the_message(corners, frames, stamp):
    """The IMU, the torso's twist, the centre of pressure and the support polygon: the driver's
    bytes read back as the messages rclpy would have serialized from the same values (the
    polygon's float32 rounded alike), for any frame length, any number of corners, NaN too."""
    base_link, world = frames
    rng = np.random.default_rng(stamp % 11 + corners)
    s = dataclasses.replace(
        state(('a',), seed=corners),
        imu_angular_velocity=rng.normal(size=3),
        imu_linear_acceleration=rng.normal(size=3) * 9.81,
        torso_velocity=rng.normal(size=3),
        torso_angular_velocity=rng.normal(size=3),
        cop=np.array([np.nan, np.nan, np.nan]) if corners == 0 else rng.normal(size=3),
        support_polygon=rng.normal(size=(corners, 2)) * 0.1,
    )
    want = reference_messages(s, stamp, base_link, world)
    world_header, polygon_header = StampedCdr(world, 8), StampedCdr(world, 4)
    support = support_cdr(world_header, polygon_header, stamp, s)
    assert support is not None
    got = {
        Imu: imu_cdr(StampedCdr(base_link, 8), stamp, s),
        TwistStamped: twist_cdr(world_header, stamp, s),
        PointStamped: support[0],
        PolygonStamped: support[1],
    }
    for kind, data in got.items():
        expected = deserialize_message(serialize_message(want[kind]), kind)
        read = deserialize_message(data, kind)
        if kind is PointStamped and corners == 0:  # NaN != NaN: compare the bits
            assert serialize_message(read)[:-24] == serialize_message(expected)[:-24]
            assert np.isnan([read.point.x, read.point.y, read.point.z]).all()
        else:
            assert read == expected, kind
    assert support_cdr(world_header, polygon_header, 0, state(('a',))) is None  # no read-out
