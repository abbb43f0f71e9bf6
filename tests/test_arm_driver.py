"""The fixed-base arms over DDS: sim_node (``plant: arm``), ik_node and fuzzy_pi_node, each its
own process, in lockstep, against the same reach in process (tests/test_arms.py ``reach``).

The graph is started as scripts/run_node.sh starts any node, with the arm's files only
(config/arms/<arm>/robot.yaml and sim.yaml for the sim; the controllers' files of
tests/test_arms.py ``files``). This test process records every state, every controller output
and every answer (reliable, keep-all: nothing lost), and checks them against
``ArmWorld`` + ``ControlStep`` in process, to the bit: the graph adds nothing but transport.
"""

from __future__ import annotations

import os
import re
import time

import numpy as np
import pytest
from fuzzypi_common.stamps import period_ns
from fuzzypi_msgs.msg import FuzzyPIState
from geometry_msgs.msg import Vector3Stamped
from graph import ROOT, BackgroundNode, NodeProcess, wait_until
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from test_arms import ARMS, REACH_DURATION, files, reach, robot_of

pytestmark = [pytest.mark.graph, pytest.mark.slow]

# Every message the graph sends, kept: the writer waits for this reader rather than drop one.
KEEP_ALL = QoSProfile(
    history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE, depth=1
)
MODE = 'fuzzy_pi'
START_TIMEOUT = 30.0  # s for the controllers to come up and match (a loaded 2-CPU machine)
# s of wall time for the sim's 1251 lockstep steps, its start included: measured 13-25 s on the
# 2 CPUs at load averages of 3-8 (other runs beside), 33 s at 10
RUN_TIMEOUT = 120.0
# [m] the hand's distance from the target at the end, 1 s after the trajectory stopped there:
# measured 21.2 mm on both arms (from 229 mm at the start). The Fuzzy-PI's integrators overshoot
# the stop (z swings through -28 mm at 6 s) and settle slowly; this is the controller's, and the
# same in process (tests/test_arms.py bounds its tracking error).
FINAL_ERROR = 0.03


def params_files(*paths: str) -> list[str]:
    return [a for p in paths for a in ('--params-file', str(ROOT / p))]


TOPICS = {
    '/joint_states': JointState,
    '/torso/angular_momentum': Vector3Stamped,
    '/fuzzy_pi/state': FuzzyPIState,
    '/arm_controller/commands': Float64MultiArray,
}


class Recorder(BackgroundNode):
    """The graph's states, controller outputs and answers, as they cross DDS: kept as their
    bytes while the graph runs (this process takes little of the 2 CPUs the graph runs on),
    read (:meth:`messages`) afterwards."""

    def __init__(self) -> None:
        super().__init__(f'arm_driver_test_{os.getpid()}')
        self.raw: dict[str, list[bytes]] = {topic: [] for topic in TOPICS}
        self.subscriptions = {
            topic: self.node.create_subscription(
                kind, topic, self.raw[topic].append, KEEP_ALL, raw=True
            )
            for topic, kind in TOPICS.items()
        }
        self.start()

    def matched(self, topic: str) -> bool:
        return self.subscriptions[topic].get_publisher_count() >= 1

    def messages(self, topic: str) -> list:
        return [deserialize_message(data, TOPICS[topic]) for data in self.raw[topic]]


def stamps(messages) -> list[int]:
    return [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in messages]


def run_graph(arm: str) -> tuple[Recorder, str, float]:
    """The lockstep graph of ``arm`` to its ``stop_after`` (REACH_DURATION): the recorder, the
    sim's log and the sim's wall time [s]. The controllers start first; the sim, last, publishes
    step 0 once ik_node and the recorder are on its state topics (``lockstep_min_subscribers:
    2``)."""
    f = files(arm)
    recorder = Recorder()
    ik_args = ['--ros-args', *params_files(*f['ik_node'])]
    ctl_args = ['--ros-args', *params_files(*f['fuzzy_pi_node']), '-p', f'mode:={MODE}']
    try:
        with (
            NodeProcess('fuzzypi_control', 'ik_node', ik_args) as ik,
            NodeProcess('fuzzypi_control', 'fuzzy_pi_node', ctl_args) as ctl,
        ):
            wait_until(
                lambda: (
                    recorder.matched('/fuzzy_pi/state')
                    and recorder.matched('/arm_controller/commands')
                ),
                START_TIMEOUT,
                'fuzzy_pi_node on /fuzzy_pi/state and ik_node on /arm_controller/commands',
            )
            sim_args = ['--ros-args', *params_files(*f['arm_world'])]
            sim_args += ['-p', f'stop_after:={REACH_DURATION}', '-p', 'lockstep_min_subscribers:=2']
            started = time.monotonic()
            with NodeProcess('fuzzypi_sim', 'sim_node', sim_args) as sim:
                wait_until(lambda: not sim.alive(), RUN_TIMEOUT, 'sim_node to finish its reach')
                wall = time.monotonic() - started
                log = sim.output()
                assert sim.proc.returncode == 0, log
            steps = round(REACH_DURATION / robot_of(arm).control_period) + 1
            # The last answer and output may still be on their way to us.
            wait_until(
                lambda: (
                    len(recorder.raw['/arm_controller/commands']) >= steps
                    and len(recorder.raw['/fuzzy_pi/state']) >= steps
                ),
                5.0,
                f'the {steps} answers and controller outputs',
            )
            for node in (ik, ctl):
                assert node.alive(), node.output()
    except BaseException:
        recorder.close()
        raise
    return recorder, log, wall


@pytest.fixture(params=ARMS)
def arm(request) -> str:
    return request.param


def test_the_lockstep_graph_reaches_and_equals_the_in_process_run(arm):
    robot = robot_of(arm)
    period = period_ns(robot.control_period)
    recorder, log, wall = run_graph(arm)
    recorder.close()
    js, momenta, outputs, commands = (recorder.messages(topic) for topic in TOPICS)
    batch = reach(arm, MODE)
    n = len(batch['positions'])
    assert n == round(REACH_DURATION / robot.control_period) + 1
    clean = f'commands ok={n} clamped=0 wrong_length=0 non_finite=0 malformed=0 unexpected=0'
    assert clean in log, log

    # The driver contract, with the arm's own joints: every state once, in order, stamped k T.
    assert stamps(js) == [k * period for k in range(n)]
    assert stamps(momenta) == [k * period for k in range(n)]
    assert stamps(outputs) == [k * period for k in range(n)]
    names = {tuple(m.name) for m in js}
    assert names == {tuple(batch['joint_names'])}, names
    assert set(robot.arm_joints) <= set(next(iter(names)))
    # A fixed base: nothing to balance, the momentum the controller pairs with is zero.
    assert not np.array([[m.vector.x, m.vector.y, m.vector.z] for m in momenta]).any()

    # Graph = in process, bit for bit: the plant's joints, the controller's axes and gains, the
    # IK's answers (the sim takes each as it is: nothing clamped, nothing refused).
    for field, key in (
        ('position', 'positions'),
        ('velocity', 'velocities'),
        ('effort', 'efforts'),
    ):
        assert np.array_equal([getattr(m, field) for m in js], batch[key]), field
    desired = np.array([[a.desired for a in m.axes] for m in outputs])
    measured = np.array([[a.measured for a in m.axes] for m in outputs])
    assert np.array_equal(desired, batch['desired'])
    assert np.array_equal(measured, batch['measured'])
    assert np.array_equal([[a.kp for a in m.axes] for m in outputs], batch['kp'])
    assert np.array_equal([[a.ki for a in m.axes] for m in outputs], batch['ki'])
    assert len(commands) == n  # one answer per state, the last one's included
    assert np.array_equal([m.data for m in commands], batch['qdot']), 'answers'

    # The hand reaches towards its target, the trajectory's end 0.23 m from the start.
    target = desired[-1]
    start, final = np.linalg.norm(target - measured[0]), np.linalg.norm(target - measured[-1])
    latency = re.findall(r'latency p50 (\S+) ms', log)
    print(
        f'\n{arm} over DDS: hand {final * 1e3:.1f} mm from its target at the end, '
        f"{start * 1e3:.1f} mm at the start; {n} lockstep steps in {wall:.1f} s (the sim's "
        f'answer latency p50 {latency[-1] if latency else "?"} ms)'
    )
    assert start > 0.2 and final < FINAL_ERROR, (start, final)
    assert np.linalg.norm(measured[-1] - measured[0]) > 0.2


@pytest.mark.parametrize(
    ('overrides', 'files_of_sim', 'expected'),
    [
        (
            ['-p', 'plant:=tank'],
            'arm_world',
            "plant must be one of ['humanoid', 'arm'], got 'tank'",
        ),
        # plant: arm without the arm's sim.yaml: the world's required parameter is named.
        (['-p', 'plant:=arm'], 'ik_node', 'initial_arm: missing'),
    ],
    ids=['unknown_plant', 'arm_without_its_sim_yaml'],
)
def test_sim_node_names_a_bad_plant_and_exits_2(overrides, files_of_sim, expected):
    args = ['--ros-args', *params_files(*files('iiwa')[files_of_sim]), *overrides]
    with NodeProcess('fuzzypi_sim', 'sim_node', args) as sim:
        wait_until(lambda: not sim.alive(), START_TIMEOUT, 'sim_node to refuse to start')
        assert sim.proc.returncode == 2, sim.output()
        assert f'cannot start: {expected}' in sim.output(), sim.output()
        assert 'Traceback' not in sim.output()
