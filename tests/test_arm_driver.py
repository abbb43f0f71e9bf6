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
import time

import numpy as np
import pytest
from fuzzypi_common.stamps import period_ns
from fuzzypi_msgs.msg import FuzzyPIState
from geometry_msgs.msg import Vector3Stamped
from graph import ROOT, BackgroundNode, NodeProcess, wait_until
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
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
# s of wall time for the sim's 1251 lockstep steps, its start included: measured 13-15 s on the
# 2 CPUs at a load average of 6, 33 s at 10
RUN_TIMEOUT = 120.0
# [m] the hand's distance from the target at the end, 1 s after the trajectory stopped there:
# measured 21.2 mm on both arms (from 229 mm at the start). The Fuzzy-PI's integrators overshoot
# the stop (z swings through -28 mm at 6 s) and settle slowly; this is the controller's, and the
# same in process (tests/test_arms.py bounds its tracking error).
FINAL_ERROR = 0.03


def params_files(*paths: str) -> list[str]:
    return [a for p in paths for a in ('--params-file', str(ROOT / p))]


class Recorder(BackgroundNode):
    """The graph's states, controller outputs and answers, as they cross DDS."""

    def __init__(self) -> None:
        super().__init__(f'arm_driver_test_{os.getpid()}')
        self.joint_states: list[JointState] = []
        self.momenta: list[Vector3Stamped] = []
        self.outputs: list[FuzzyPIState] = []
        self.commands: list[Float64MultiArray] = []
        n = self.node
        n.create_subscription(JointState, '/joint_states', self.joint_states.append, KEEP_ALL)
        n.create_subscription(
            Vector3Stamped, '/torso/angular_momentum', self.momenta.append, KEEP_ALL
        )
        self.state_sub = n.create_subscription(
            FuzzyPIState, '/fuzzy_pi/state', self.outputs.append, KEEP_ALL
        )
        self.command_sub = n.create_subscription(
            Float64MultiArray, '/arm_controller/commands', self.commands.append, KEEP_ALL
        )
        self.start()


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
                    recorder.state_sub.get_publisher_count() >= 1
                    and recorder.command_sub.get_publisher_count() >= 1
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
                lambda: len(recorder.commands) >= steps and len(recorder.outputs) >= steps,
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
    try:
        batch = reach(arm, MODE)
    finally:
        recorder.close()
    n = len(batch['positions'])
    assert n == round(REACH_DURATION / robot.control_period) + 1
    clean = f'commands ok={n} clamped=0 wrong_length=0 non_finite=0 malformed=0 unexpected=0'
    assert clean in log, log

    # The driver contract, with the arm's own joints: every state once, in order, stamped k T.
    js = recorder.joint_states
    assert stamps(js) == [k * period for k in range(n)]
    assert stamps(recorder.momenta) == [k * period for k in range(n)]
    assert stamps(recorder.outputs) == [k * period for k in range(n)]
    names = {tuple(m.name) for m in js}
    assert names == {tuple(batch['joint_names'])}, names
    assert set(robot.arm_joints) <= set(next(iter(names)))
    # A fixed base: nothing to balance, the momentum the controller pairs with is zero.
    assert not np.array([[m.vector.x, m.vector.y, m.vector.z] for m in recorder.momenta]).any()

    # Graph = in process, bit for bit: the plant's joints, the controller's axes and gains, the
    # IK's answers (the sim takes each as it is: nothing clamped, nothing refused).
    for field, key in (
        ('position', 'positions'),
        ('velocity', 'velocities'),
        ('effort', 'efforts'),
    ):
        assert np.array_equal([getattr(m, field) for m in js], batch[key]), field
    desired = np.array([[a.desired for a in m.axes] for m in recorder.outputs])
    measured = np.array([[a.measured for a in m.axes] for m in recorder.outputs])
    assert np.array_equal(desired, batch['desired'])
    assert np.array_equal(measured, batch['measured'])
    assert np.array_equal([[a.kp for a in m.axes] for m in recorder.outputs], batch['kp'])
    assert np.array_equal([[a.ki for a in m.axes] for m in recorder.outputs], batch['ki'])
    assert len(recorder.commands) == n  # one answer per state, the last one's included
    assert np.array_equal([m.data for m in recorder.commands], batch['qdot']), 'answers'

    # The hand reaches towards its target, the trajectory's end 0.23 m from the start.
    target = desired[-1]
    start, final = np.linalg.norm(target - measured[0]), np.linalg.norm(target - measured[-1])
    print(
        f'\n{arm} over DDS: hand {final * 1e3:.1f} mm from its target at the end, '
        f'{start * 1e3:.1f} mm at the start; {n} lockstep steps in {wall:.1f} s'
    )
    assert start > 0.2 and final < FINAL_ERROR, (start, final)
    assert np.linalg.norm(measured[-1] - measured[0]) > 0.2
