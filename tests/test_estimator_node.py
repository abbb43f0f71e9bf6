"""estimator_node over DDS, and the whole controller chain from a driver that publishes only what a
real humanoid driver does (/joint_states, /imu/torso, /clock): the driver contract of the README.

Every node is its real process (tests/graph.py); the test process is one more DDS participant.
"""

from __future__ import annotations

import json
import math
import subprocess
from collections import Counter

import numpy as np
import pytest
from fuzzypi_bag.reader import BagReader
from fuzzypi_common.stamps import header_ns, set_stamp
from fuzzypi_control.config import read_urdf, robot_parameters
from fuzzypi_control.estimator import estimator_step
from fuzzypi_experiments.estimator_accuracy import load_comparison
from fuzzypi_experiments.params import node_parameters
from fuzzypi_msgs.msg import FuzzyPIState
from fuzzypi_sim.config import WorldConfig
from fuzzypi_sim.world import HumanoidWorld
from geometry_msgs.msg import PoseStamped, Vector3Stamped
from graph import RUN_NODE, NodeProcess, run_experiment, wait_until
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Imu, JointState
from test_sim_node import QOS, Peer, driver_args, step_of

pytestmark = pytest.mark.graph

ROBOT = ['--params-file', 'config/robot.yaml']
ESTIMATOR = ['--ros-args', *ROBOT, '--params-file', 'config/estimator.yaml']
IK = ['--ros-args', *ROBOT, '--params-file', 'config/ik.yaml']
CONTROLLER = ['--ros-args', *ROBOT, '--params-file', 'config/fuzzy_pi.yaml']
PERIOD_NS = 4_000_000
TORSO = ('pose', 'angular_momentum')
DEEP = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
TOPICS = {
    '/joint_states': JointState,
    '/torso/pose': PoseStamped,
    '/torso/angular_momentum': Vector3Stamped,
    '/truth/torso/pose': PoseStamped,
    '/truth/torso/angular_momentum': Vector3Stamped,
    '/fuzzy_pi/state': FuzzyPIState,
}


class ChainPeer(Peer):
    """The test's view of the graph: the estimate, the truth and the controller's answers."""

    def __init__(self) -> None:
        super().__init__(policy=None)
        # Deep queues: a test process spinning on a loaded machine must not lose a step.
        self.got: dict[str, list] = {topic: [] for topic in TOPICS}
        for topic, kind in TOPICS.items():
            self.node.create_subscription(kind, topic, self.got[topic].append, DEEP)

    def publishers_of(self, topic: str) -> set[str]:
        return {info.node_name for info in self.node.get_publishers_info_by_topic(topic)}

    def by_step(self, topic: str) -> dict[int, object]:
        return {step_of(m): m for m in self.got[topic]}


def vectors(msgs) -> np.ndarray:
    return np.array([[m.vector.x, m.vector.y, m.vector.z] for m in msgs])


def positions(msgs) -> np.ndarray:
    return np.array([[m.pose.position.x, m.pose.position.y, m.pose.position.z] for m in msgs])


def test_the_controller_chain_runs_on_a_driver_that_publishes_only_the_contract():
    """mock_driver with torso_state estimator: nothing on /torso/* from the driver; the driver
    waits for the estimator before step 0; then ik_node and fuzzy_pi_node run on the estimate,
    every step answered once (a step the driver re-sends, the lockstep's resend on a slow
    start, gets one estimate more and its second answer is counted as unexpected)."""
    driver = driver_args(
        torso_state='estimator', stop_after=0.4, payload_mass=5.0, lockstep_min_subscribers=2
    )
    with (
        ChainPeer() as peer,
        NodeProcess('fuzzypi_control', 'ik_node', IK),
        NodeProcess('fuzzypi_control', 'fuzzy_pi_node', CONTROLLER),
        NodeProcess('fuzzypi_sim', 'mock_driver', driver) as mock,
    ):
        wait_until(lambda: 'waiting for' in mock.output(), 60, 'the driver to wait')
        peer.spin_until(lambda: 'estimator_node' in mock.output(), 30, 'the estimator wanted')
        peer.drain(1.0)
        assert peer.got['/joint_states'] == [] and mock.alive()  # no step 0 without it
        # min_subscribers 3: this test's two subscriptions of each output and the consumer's.
        args = [*ESTIMATOR, '-p', 'estimator_node:payload_mass:=5.0']
        args += ['-p', 'estimator_node:min_subscribers:=3']
        with NodeProcess('fuzzypi_control', 'estimator_node', args) as estimator:
            for topic in ('/torso/pose', '/torso/angular_momentum'):
                peer.spin_until(
                    lambda t=topic: peer.publishers_of(t) == {'estimator_node'},
                    30,
                    f'estimator_node, and only it, on {topic}',
                )
            try:
                peer.spin_until(lambda: not mock.alive(), 120, 'mock_driver to finish')
            except AssertionError as exc:
                raise AssertionError(f'{exc}\n{estimator.output()}\n{mock.output()}') from None
            peer.drain()
            assert estimator.alive(), estimator.output()
        log = mock.output()
    assert mock.proc.returncode == 0, log
    resent = log.count('publishing it again')
    assert 'ok=101' in log and f'unexpected={resent}' in log, log
    # Every state the driver published (each once, or again when re-sent) got one estimate
    # with its stamp, and the controller answered on it.
    sent = Counter(step_of(m) for m in peer.got['/joint_states'])
    assert sorted(sent) == list(range(101)) and sum(sent.values()) == 101 + resent
    for topic in TOPICS:
        assert Counter(step_of(m) for m in peer.got[topic]) == sent, topic
    # The mock's torso stands still: its truth is the arm's momentum alone, which the estimator
    # (a zero gyro, still legs) reproduces; the pose is the IMU's orientation and the legs'.
    estimate, truth = (
        peer.by_step('/torso/angular_momentum'),
        peer.by_step('/truth/torso/angular_momentum'),
    )
    steps = sorted(sent)
    momentum = vectors([truth[k] for k in steps])
    np.testing.assert_allclose(vectors([estimate[k] for k in steps]), momentum, atol=1e-12)
    assert np.abs(momentum[:, 1]).max() > 1e-3  # the arm did move
    estimated = positions(peer.got['/torso/pose'])
    assert np.ptp(estimated, axis=0).max() < 1e-12  # legs still: the torso does not move
    # The mock stands its torso at a rounded height (torso_position, 1.09 m); the legs put it
    # where the joint angles and the ground do.
    assert abs(estimated[0, 2] - positions(peer.got['/truth/torso/pose'])[0, 2]) < 0.01


def world_messages(k: int, state, frame: str = 'torso') -> tuple[JointState, Imu]:
    joints = JointState(name=list(state.joint_names))
    joints.position = [float(v) for v in state.positions]
    joints.velocity = [float(v) for v in state.velocities]
    imu = Imu()
    imu.header.frame_id = frame
    o, w = imu.orientation, imu.angular_velocity
    o.x, o.y, o.z, o.w = (float(v) for v in state.torso_orientation)
    w.x, w.y, w.z = (float(v) for v in state.imu_angular_velocity)
    for msg in (joints, imu):
        set_stamp(msg.header.stamp, k * PERIOD_NS)
    return joints, imu


def test_estimator_node_answers_each_pair_with_its_stamp_and_refuses_bad_input():
    with HumanoidWorld(WorldConfig(settle_time=0.5)) as world:
        reach = [0.3, 0.0, 0.0, -0.2, 0.0, 0.0, 0.0]
        states = [world.state(), *(world.step(reach) for _ in range(3))]
    good = [world_messages(k, s) for k, s in enumerate(states)]
    nan_joints, _ = world_messages(1, states[1])
    nan_joints.position = [math.nan] * len(nan_joints.position)
    _, foreign_imu = world_messages(2, states[2], frame='pelvis')
    # (pair, answered?): a good pair; the same again (a re-sent step); a NaN joint state; an IMU
    # in a foreign frame; a good pair; an older stamp than the last estimate.
    script = [
        (good[0], True),
        (good[0], True),
        ((nan_joints, good[1][1]), False),
        ((good[2][0], foreign_imu), False),
        (good[3], True),
        (good[2], False),
    ]
    with (
        ChainPeer() as peer,
        NodeProcess('fuzzypi_control', 'estimator_node', ESTIMATOR) as node,
    ):
        joints_pub = peer.node.create_publisher(JointState, '/joint_states', QOS)
        imu_pub = peer.node.create_publisher(Imu, '/imu/torso', QOS)
        peer.spin_until(
            lambda: (
                joints_pub.get_subscription_count() >= 1
                and imu_pub.get_subscription_count() >= 1
                and peer.publishers_of('/torso/pose') == {'estimator_node'}
            ),
            60,
            'estimator_node to match',
        )
        peer.drain(0.5)
        expected = 0
        for (joints, imu), answered in script:
            joints_pub.publish(joints)
            imu_pub.publish(imu)
            expected += answered
            peer.drain(0.3 if answered else 1.1)  # each refusal its own (1 s throttled) warning
            peer.spin_until(lambda n=expected: len(peer.momenta) >= n, 10, 'an estimate')
        peer.drain(1.0)
        assert node.alive()
        log = node.output()
    assert [step_of(m) for m in peer.poses] == [0, 0, 3]
    assert [step_of(m) for m in peer.momenta] == [0, 0, 3]
    assert {m.header.frame_id for m in peer.poses + peer.momenta} == {'world'}
    assert 'non-finite joint position' in log and "IMU in frame 'pelvis'" in log
    assert 'older than the last estimate' in log and '(3 rejected so far)' in log
    # The node adds nothing: the in-process core fed the same pairs gives the same doubles.
    values = node_parameters('estimator_node', ('config/robot.yaml', 'config/estimator.yaml'))
    core = estimator_step(values, read_urdf(robot_parameters(values)))
    expected_momenta = []
    for k in (0, 3):
        joints, imu = good[k]
        core.joint_state(header_ns(joints), joints.name, joints.position, joints.velocity)
        o, w = imu.orientation, imu.angular_velocity
        e = core.imu(header_ns(imu), 'torso', (o.x, o.y, o.z, o.w), (w.x, w.y, w.z))
        expected_momenta.append(e.angular_momentum)
    got = vectors(peer.momenta)
    assert np.array_equal(got[[0, 2]], np.array(expected_momenta))
    assert np.array_equal(got[0], got[1])


@pytest.mark.parametrize(
    ('package', 'executable', 'args', 'message'),
    [
        (
            'fuzzypi_control',
            'estimator_node',
            [*ESTIMATOR, '-p', 'estimator_node:feet:=[l_foot,l_toe]'],
            "feet: 'l_toe' is not a link",
        ),
        (
            'fuzzypi_sim',
            'mock_driver',
            driver_args(torso_state='both'),
            "torso_state must be 'truth' or 'estimator'",
        ),
    ],
)
def test_a_bad_configuration_exits_2_naming_it(package, executable, args, message):
    with NodeProcess(package, executable, args) as node:
        wait_until(lambda: not node.alive(), 60, f'{executable} to exit')
        assert node.proc.returncode == 2, node.output()
        assert message in node.output()


def test_in_truth_mode_the_driver_publishes_its_truth_on_both():
    with ChainPeer() as peer, NodeProcess('fuzzypi_sim', 'mock_driver', driver_args()):
        peer.policy = lambda k: [0.2] * 7

        def steps() -> list[int]:  # those the test saw on all four topics
            seen = [set(peer.by_step(f'{p}/torso/{t}')) for p in ('', '/truth') for t in TORSO]
            return sorted(set.intersection(*seen))

        peer.spin_until(lambda: len(steps()) > 20, 60, '20 steps on all four topics')
        peer.drain(0.5)
    seen = steps()
    for topic, values in (('angular_momentum', vectors), ('pose', positions)):
        contract, truth = peer.by_step(f'/torso/{topic}'), peer.by_step(f'/truth/torso/{topic}')
        assert np.array_equal(values([contract[k] for k in seen]), values([truth[k] for k in seen]))


@pytest.mark.slow
def test_the_paper_graph_runs_and_records_on_the_estimate(tmp_path):
    """run_experiment's estimated run: sim_node with torso_state estimator, estimator_node in the
    graph, the truth recorded beside the estimate; every step once, the estimate within the
    issue's 2 mm, and replay_check recomputes the controller side identically from the bag."""
    steps = 300  # 1.2 s
    run_experiment(
        *('--only', 'mass_fuzzy_pi_estimated', '--estimated-as-graph', '--duration', '1.2'),
        *('--bags', str(tmp_path), '--no-analysis'),
        timeout=300,
    )
    bag = tmp_path / 'mass_fuzzy_pi_estimated'
    with BagReader(bag) as reader:
        counts = {name: t.count for name, t in reader.topics.items()}
        effective = [m.msg.data for m in reader.messages('/estimator_node/effective_parameters')]
    for topic in ('/joint_states', '/imu/torso', '/torso/pose', '/torso/angular_momentum'):
        assert counts[topic] == steps + 1, counts
    assert counts['/truth/torso/pose'] == counts['/truth/torso/angular_momentum'] == steps + 1
    assert counts['/fuzzy_pi/state'] == steps + 1
    assert len(effective) == 1 and 'payload_mass: 5.0' in effective[0]
    sim_log = (bag / 'logs' / 'sim.log').read_text()
    assert f'ok={steps + 1}' in sim_log and 'unexpected=0' in sim_log
    accuracy = load_comparison(bag).accuracy()
    assert accuracy['steps'] == steps + 1 and accuracy['position_max_mm'] <= 2.0, accuracy
    print('\n' + json.dumps(accuracy))
    replay = subprocess.run(
        [str(RUN_NODE), 'fuzzypi_experiments', 'replay_check', '--exact', str(bag)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert replay.returncode == 0, replay.stdout + replay.stderr
    assert f'/arm_controller/commands: {steps + 1} recorded, {steps + 1} computed, 0 differ' in (
        replay.stdout
    )
