"""Faults the graph survives, over DDS between the real node processes (docs/driver-contract.md,
"Faults the graph survives")."""

from __future__ import annotations

import time

import numpy as np
import pytest
from fuzzypi_msgs.msg import FuzzyPIState
from graph import CONFIG, BackgroundNode, NodeProcess, wait_until
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray

pytestmark = [pytest.mark.graph, pytest.mark.timeout(300)]
QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
STOP_AFTER = 0.4  # s of sim time per sim run: 101 steps


def params(*own: str) -> list[str]:
    args = ['--ros-args', '--params-file', str(CONFIG / 'robot.yaml')]
    for name in own:
        args += ['--params-file', str(CONFIG / name)]
    return args


class Listener(BackgroundNode):
    """The test's view of the graph: every command and controller state, in arrival order."""

    def __init__(self) -> None:
        super().__init__('fault_listener')
        self.commands: list[list[float]] = []
        self.sequence: list[int] = []  # each command's number in its publisher's stream (from 1)
        self.states: list[FuzzyPIState] = []
        self.node.create_subscription(
            Float64MultiArray, '/arm_controller/commands', self._on_command, QOS
        )
        self.node.create_subscription(FuzzyPIState, '/fuzzy_pi/state', self.states.append, QOS)
        self.start()

    def _on_command(self, msg: Float64MultiArray, info: dict) -> None:
        self.commands.append(list(msg.data))
        self.sequence.append(info['publication_sequence_number'])

    def sees(self, *topics: str) -> bool:
        """Whether the graph shows a publisher on each of ``topics`` to this listener."""
        return all(self.node.count_publishers(t) >= 1 for t in topics)


def stamp_s(message) -> float:
    """A message's header stamp [s]."""
    return message.header.stamp.sec + message.header.stamp.nanosec * 1e-9


def accelerations(commands, sequence) -> np.ndarray:
    """What the listener's commands prove about the acceleration [rad/s^2], one row per command:
    its change from the command before it over the control periods between them, by sequence
    number (a listener may miss commands: it matches a new publisher after its first ones, and a
    reliable keep-last writer overwrites what a loaded reader did not take). Each stream (its
    numbers start at 1) is taken to start from rest: its first command seen, numbered n, is
    within n periods of acceleration from zero."""
    q, n = np.asarray(commands, dtype=float), np.asarray(sequence)
    rows = [np.abs(q[0]) / n[0]]
    for i in range(len(q) - 1):
        gap = n[i + 1] - n[i]
        rows.append(np.abs(q[i + 1] - q[i]) / gap if gap > 0 else np.abs(q[i + 1]) / n[i + 1])
    return np.array(rows) / 0.004


def run_sim(payload: float = 5.0) -> int:
    sim_args = [
        *params('sim.yaml'),
        *('-p', f'sim_node:stop_after:={STOP_AFTER}', '-p', f'sim_node:payload_mass:={payload}'),
    ]
    with NodeProcess('fuzzypi_sim', 'sim_node', sim_args) as sim:
        wait_until(lambda: not sim.alive(), 120.0, 'the sim to finish its run')
        assert sim.proc.returncode == 0, sim.output()
        assert 'unexpected=0' in sim.output()
        return sim.proc.returncode


def test_a_restarted_sim_with_its_clock_from_zero_is_followed_again():
    """The controller and the IK resynchronise to a driver whose clock starts again from zero
    (a restarted simulator) instead of refusing every step as old: the second run is the
    first one again, command for command."""
    listener = Listener()
    try:
        with (
            NodeProcess('fuzzypi_control', 'ik_node', params('ik.yaml')) as ik,
            NodeProcess('fuzzypi_control', 'fuzzy_pi_node', params('fuzzy_pi.yaml')) as ctl,
        ):
            steps = round(STOP_AFTER / 0.004) + 1
            wait_until(
                lambda: listener.sees('/arm_controller/commands', '/fuzzy_pi/state'),
                60.0,
                'the controller side on the graph',
            )
            run_sim()
            wait_until(lambda: len(listener.commands) >= steps, 20.0, 'the first run answered')
            first = list(listener.commands)
            run_sim()  # a new process: its /clock starts at 0 again
            wait_until(
                lambda: len(listener.commands) >= 2 * steps and len(listener.states) >= 2 * steps,
                20.0,
                'the second run',
            )
            assert ik.alive() and ctl.alive()
            ik_log, ctl_log = ik.output(), ctl.output()
    finally:
        listener.close()
    assert len(first) == steps and listener.commands[steps:] == first
    stamps = [s.header.stamp.sec * 10**9 + s.header.stamp.nanosec for s in listener.states]
    assert stamps[:steps] == stamps[steps:] == [k * 4_000_000 for k in range(steps)]
    assert "the driver's clock started again" in ik_log
    assert "the driver's clock started again; the trajectory starts over" in ctl_log
    assert listener.states[-1].rejected_inputs == 0  # nothing refused as old


def flushed_joint_states(mcap) -> int:
    """/joint_states messages in the complete chunks a running recorder has handed to the OS."""
    from fuzzypi_bag.reader import DAMAGE_ERRORS
    from mcap.records import Channel, Message
    from mcap.stream_reader import StreamReader

    if not mcap.exists():
        return 0
    channel, count = None, 0
    with mcap.open('rb') as f:
        try:
            for record in StreamReader(f, validate_crcs=True).records:
                if isinstance(record, Channel) and record.topic == '/joint_states':
                    channel = record.id
                elif isinstance(record, Message) and record.channel_id == channel:
                    count += 1
        except DAMAGE_ERRORS:  # the open end of a file being written
            pass
    return count


def test_a_killed_recorder_leaves_the_graph_running_and_its_bag_recoverable(tmp_path):
    import signal
    import subprocess

    from fuzzypi_bag.reader import BagReader
    from graph import RUN_NODE

    bag = tmp_path / 'bag'
    listener = Listener()
    rec_args = [
        '--ros-args', '--params-file', str(CONFIG / 'bag.yaml'), '-p', f'bag_record:output:={bag}',
        '-p', 'bag_record:topics:=[/joint_states,/torso/angular_momentum,/arm_controller/commands]',
        '-p', 'bag_record:flush_period:=0.25',
    ]  # fmt: skip
    try:
        with (
            NodeProcess('fuzzypi_bag', 'bag_record', rec_args) as recorder,
            NodeProcess('fuzzypi_control', 'ik_node', params('ik.yaml')),
            NodeProcess('fuzzypi_control', 'fuzzy_pi_node', params('fuzzy_pi.yaml')),
        ):
            sim_args = [*params('sim.yaml'), '-p', 'sim_node:stop_after:=3.0']
            sim_args += ['-p', 'sim_node:lockstep_min_subscribers:=2']  # the recorder too
            wait_until(lambda: listener.sees('/arm_controller/commands'), 60.0, 'the IK')
            with NodeProcess('fuzzypi_sim', 'sim_node', sim_args) as sim:
                # Killed once a chunk is on disk (a kill before the first flush leaves nothing
                # to recover: CI once killed it 150 steps in, before its 1 s flush timer fired).
                mcap = bag / 'bag.mcap'
                wait_until(lambda: flushed_joint_states(mcap) > 0, 60.0, 'a chunk on disk')
                assert sim.alive(), 'the run ended before the kill: make it longer'
                recorder.send(signal.SIGKILL)  # no finalising, no metadata.yaml
                wait_until(lambda: not sim.alive(), 120.0, 'the sim to finish without it')
                assert sim.proc.returncode == 0, sim.output()  # the graph did not notice
                sim_log = sim.output()
    finally:
        listener.close()
    assert 'ok=751' in sim_log and 'unexpected=0' in sim_log  # every step of 3 s answered
    assert not (bag / 'metadata.yaml').exists()
    fixed = subprocess.run(
        [str(RUN_NODE), 'fuzzypi_bag', 'bag_recover', str(bag)],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert fixed.returncode == 0, fixed.stdout + fixed.stderr
    with BagReader(bag) as reader:
        stamps = [m.msg.header.stamp.sec * 10**9 + m.msg.header.stamp.nanosec
                  for m in reader.messages('/joint_states')]  # fmt: skip
    # A prefix of the run: from step 0, no gap: the chunks flushed before the kill.
    assert 0 < len(stamps) < 751, len(stamps)
    assert stamps == [k * 4_000_000 for k in range(len(stamps))]


def test_a_restarted_controller_takes_over_without_a_jump_beyond_the_acceleration_limits():
    """fuzzy_pi_node stopped mid-reach and started again: the lockstep sim waits (and resends),
    the new controller starts the reach over from where the hand is, and the IK's acceleration
    limits ramp the joint commands across the switch."""

    limits = np.array([5.0, 5.0, 5.0, 5.0, 10.0, 10.0, 10.0])
    ik_args = [*params('ik.yaml'), '-p', f'ik_node:arm_acceleration_limits:={limits.tolist()}']
    sim_args = [*params('sim.yaml'), '-p', 'sim_node:stop_after:=3.0']  # 2 s after the restart
    sim_args += ['-p', 'sim_node:payload_mass:=5.0']
    listener = Listener()
    controllers = [NodeProcess('fuzzypi_control', 'fuzzy_pi_node', params('fuzzy_pi.yaml'))]
    try:
        with NodeProcess('fuzzypi_control', 'ik_node', ik_args) as ik:
            wait_until(
                lambda: listener.sees('/arm_controller/commands', '/fuzzy_pi/state'),
                60.0,
                'the controller side on the graph',
            )
            with NodeProcess('fuzzypi_sim', 'sim_node', sim_args) as sim:
                wait_until(lambda: len(listener.commands) > 250, 60.0, 'the reach under way')
                controllers[0].stop()  # (its exit code on SIGINT is not the claim here)
                controllers.append(
                    NodeProcess('fuzzypi_control', 'fuzzy_pi_node', params('fuzzy_pi.yaml'))
                )
                wait_until(lambda: not sim.alive(), 120.0, 'the sim to finish')
                assert sim.proc.returncode == 0, sim.output()
            assert ik.alive()
    finally:
        for controller in controllers:
            controller.stop()
        listener.close()
    assert len(listener.commands) >= 400  # (the listener may have matched after a few steps)
    steps = accelerations(listener.commands, listener.sequence)
    assert np.all(steps <= limits * (1 + 1e-9)), steps.max(axis=0)
    # The second controller started its reach over: its trajectory's clock runs from where it
    # took over, behind the sim's (the first controller's ran with it). Not its first state
    # only: the listener may match the new publisher after that one (seen under load).
    restarted = [
        s for s in listener.states
        if stamp_s(s) - s.trajectory_time > 0.5
    ]  # fmt: skip
    assert restarted, [(stamp_s(s), s.trajectory_time) for s in listener.states[::40]]


def test_a_killed_ik_node_in_realtime_stops_the_arm_and_a_new_one_takes_over_smoothly():
    """Realtime mode, as on a robot: ik_node SIGKILLed mid-reach - the driver's watchdog (the
    last line) zeroes the arm; a restarted ik_node starts from rest and ramps its commands
    within the acceleration limits (no jump)."""
    import signal

    from sensor_msgs.msg import JointState

    limits = np.array([5.0, 5.0, 5.0, 5.0, 10.0, 10.0, 10.0])
    ik_args = [*params('ik.yaml'), '-p', f'ik_node:arm_acceleration_limits:={limits.tolist()}']
    ik_args += ['-p', 'ik_node:cmd_timeout:=0.1']
    sim_args = [*params('sim.yaml'), '-p', 'sim_node:mode:=realtime']
    sim_args += ['-p', 'sim_node:payload_mass:=5.0', '-p', 'sim_node:command_timeout:=0.1']
    # As a robot's control processes run (config/realtime.yaml, no wake-up request). Once, beside
    # a make demo, the new ik_node on the default scheduler gave no 100 commands in 90 s: a node
    # that gets too little CPU to catch up with the 250 Hz states pairs nothing, as fuzzy_pi_node
    # keeps 20 steps of momentum to pair its poses with (the likely cause; the failure message
    # now carries the nodes' logs).
    realtime = ['-p', 'thread_priority:=10']
    ik_args += realtime
    sim_args += realtime
    controller_args = [*params('fuzzy_pi.yaml'), *realtime]
    listener = Listener()
    joints: list[JointState] = []
    listener.node.create_subscription(JointState, '/joint_states', joints.append, QOS)
    try:
        with (
            NodeProcess('fuzzypi_control', 'fuzzy_pi_node', controller_args) as controller,
            NodeProcess('fuzzypi_sim', 'sim_node', sim_args) as sim,
        ):
            first = NodeProcess('fuzzypi_control', 'ik_node', ik_args)
            try:
                wait_until(lambda: len(listener.commands) > 200, 90.0, 'the reach under way')
                first.send(signal.SIGKILL)
                first.wait(10.0)
            finally:
                first.stop()
            killed_at = len(listener.commands)
            wait_until(lambda: 'watchdog: no valid command' in sim.output(), 30.0, 'the watchdog')
            # 1 s of sim time after the newest state in when the watchdog's line was: a loaded
            # listener's newest state may still be older than the watchdog, so not a count.
            tripped = stamp_s(joints[-1])
            wait_until(lambda: stamp_s(joints[-1]) >= tripped + 1.0, 30.0, 'the arm after it')
            arm = [joints[-1].name.index(j) for j in ('r_shoulder_pitch', 'r_elbow_pitch')]
            resting = max(abs(joints[-1].velocity[i]) for i in arm)
            # The dead node's last commands may still be on their way to a loaded listener:
            # once none has come for 1 s, they are all in (nobody else publishes commands).
            count = [len(listener.commands), time.monotonic()]

            def drained() -> bool:
                if len(listener.commands) != count[0]:
                    count[:] = [len(listener.commands), time.monotonic()]
                return time.monotonic() - count[1] > 1.0

            wait_until(drained, 30.0, "the dead ik_node's last commands")
            resumed_at = len(listener.commands)
            with NodeProcess('fuzzypi_control', 'ik_node', ik_args) as second:
                try:
                    wait_until(
                        lambda: len(listener.commands) > resumed_at + 100, 90.0, 'the new ik_node'
                    )
                except AssertionError as exc:
                    raise AssertionError(
                        f'{exc}: {len(listener.commands) - resumed_at} commands since; '
                        f'new ik_node:\n{second.output()[-3000:]}\n'
                        f'fuzzy_pi_node:\n{controller.output()[-3000:]}\nsim:\n{sim.output()[-2000:]}'
                    ) from exc
                assert second.alive() and sim.alive()
    finally:
        listener.close()
    assert resting < 0.02, resting  # the arm came to rest without its IK
    assert killed_at <= resumed_at
    steps = accelerations(listener.commands[resumed_at:], listener.sequence[resumed_at:])
    assert np.all(steps <= limits * (1 + 1e-9)), steps.max(axis=0)  # from rest, ramped
