"""A realtime graph, two ways to upset it, and what the robot's side says about it:

- a controller slowed on purpose (late answers, skipped ones): ``/diagnostics``, the sim's
  progress line and the runner's summary (``realtime_figures``, from the bag) give the same
  count of ticks answered in time, and of the late and the missing answers;
- the controllers' process killed mid-reach: the sim's watchdog halts the arm within the
  acceleration limits config/realtime.yaml ships, and the arm comes to rest.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml
from fuzzypi_bag.reader import BagReader
from fuzzypi_experiments.realtime_figures import realtime_figures
from fuzzypi_sim.config import ARM_JOINTS
from graph import CONFIG, ROOT, NodeProcess, wait_until

PERIOD = 0.004
PROGRESS = re.compile(
    r'sim_time=(?P<t>[\d.]+) .* ticks (?P<hz>[\d.]+) Hz stale=(?P<stale>\d+) of (?P<judged>\d+) '
    r'\(late (?P<late>\d+), missing (?P<missing>\d+)\) latency p50 (?P<p50>[\d.na]+) ms '
    r'p99 (?P<p99>[\d.na]+) ms'
)


def recorder(bag, topics: list[str]) -> NodeProcess:
    listed = f'bag_record:topics:=[{",".join(topics)}]'
    return NodeProcess('fuzzypi_bag', 'bag_record', [
        '--ros-args', '--params-file', str(CONFIG / 'bag.yaml'),
        '-p', f'bag_record:output:={bag}', '-p', listed])  # fmt: skip


def realtime_sim(stop_after: float, *extra: str) -> NodeProcess:
    return NodeProcess('fuzzypi_sim', 'sim_node', [
        '--ros-args', '--params-file', str(CONFIG / 'robot.yaml'),
        '--params-file', str(CONFIG / 'sim.yaml'), *extra,
        '-p', 'sim_node:mode:=realtime', '-p', f'sim_node:stop_after:={stop_after}'])  # fmt: skip


def stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGINT)
        try:
            proc.wait(10.0)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(10.0)


def last_diagnostics(bag) -> dict[str, str]:
    with BagReader(bag) as reader:
        last = list(reader.messages('/diagnostics'))[-1].msg
    (status,) = [s for s in last.status if s.hardware_id == 'sim_node']
    return {kv.key: kv.value for kv in status.values}


@pytest.mark.graph
def test_diagnostics_the_sims_log_and_the_runners_summary_agree_on_a_slowed_controller(tmp_path):
    bag = tmp_path / 'bag'
    # The momentum is recorded too, so that the sim's realtime start (realtime_start_timeout)
    # can wait for the whole graph: the controller and the recorder on /joint_states, the
    # recorder on the momentum. Ticking at once instead, the sim lost its first states to the
    # recorder's discovery of it (tens to a hundred and more), and the late answers to those
    # states counted as missing in the bag's figures.
    topics = ['/joint_states', '/arm_controller/commands', '/sim_node/ticks', '/diagnostics',
              '/torso/angular_momentum']  # fmt: skip
    # Every 10th state answered after 2.8 ms (as the next tick starts, while the sim steps),
    # every 25th not at all.
    controller = subprocess.Popen(
        [sys.executable, str(ROOT / 'tests' / 'slow_controller.py'), '10', '2.8', '25'],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True,
    )  # fmt: skip
    try:
        with recorder(bag, topics) as rec:
            wait_until(lambda: 'recording' in rec.output().lower(), 60.0, 'the recorder')
            time.sleep(2.0)  # the controller and the recorder discover each other
            graph = ('-p', 'sim_node:realtime_start_timeout:=30.0',
                     '-p', 'sim_node:lockstep_min_subscribers:=2')  # fmt: skip
            with realtime_sim(2.0, '-p', 'sim_node:command_timeout:=0.0', *graph) as sim:
                wait_until(lambda: sim.returncode is not None, 120.0, 'the sim to finish')
                log = sim.output()
                assert sim.returncode == 0, log[-3000:]
    finally:
        stop(controller)
    assert 'realtime: graph complete' in log, log[-3000:]
    f = realtime_figures(bag)
    diag = last_diagnostics(bag)
    line = list(PROGRESS.finditer(log))[-1]
    assert float(line['t']) == 2.0, log[-2000:]  # the line of the last tick
    summary = f.summary()
    # The runner's summary and the sim's final /diagnostics: the same count, the same reasons.
    assert f.ticks == int(diag['ticks']) == 500, summary
    assert (f.judged, f.stale) == (int(diag['judged_ticks']), int(diag['stale_ticks'])), summary
    assert (len(f.late), len(f.missing)) == (
        int(diag['stale_late']),
        int(diag['stale_missing']),
    ), (summary, diag)
    for key, value in (('p50', f.latency_p50_ms), ('p99', f.latency_p99_ms)):
        assert f'{value:.2f}' == diag[f'latency_{key}_ms'], (summary, diag)
    assert f'{f.latency_max_ms:.2f}' == diag['latency_max_ms'], (summary, diag)
    assert abs(250 * f.rate_share - float(diag['tick_rate_hz'])) <= 0.05 + 1e-9, (summary, diag)
    # The sim's last progress line: the same stale ticks; the last answers' reasons may still
    # have been on their way.
    assert (int(line['stale']), int(line['judged'])) == (f.stale, f.judged), (line[0], summary)
    assert int(line['late']) <= len(f.late) and int(line['missing']) <= len(f.missing)
    assert int(line['late']) + int(line['missing']) >= f.stale - 2, (line[0], summary)
    # The slowing shows, both ways: late answers and missing ones.
    assert f.late and f.missing, summary
    assert (f.commands_not_recorded, f.ticks_not_recorded, f.states_not_recorded) == (0, 0, 0)


def shipped_acceleration_limits() -> np.ndarray:
    doc = yaml.safe_load((CONFIG / 'realtime.yaml').read_text())
    return np.array(doc['/**']['ros__parameters']['arm_acceleration_limits'])


@pytest.mark.graph
def test_the_realtime_graph_halts_within_the_shipped_limits_when_the_controllers_die(tmp_path):
    limits = shipped_acceleration_limits()
    bag = tmp_path / 'bag'
    realtime = ['--params-file', str(CONFIG / 'realtime.yaml')]
    # A lower priority than the shipped one and no CPU wake-up request: beside other tests.
    gentle = ['-p', 'thread_priority:=10', '-p', 'cpu_wakeup_latency:=-1']
    controllers = NodeProcess('fuzzypi_control', 'arm_controllers', [
        '--ros-args', '--params-file', str(CONFIG / 'robot.yaml'),
        '--params-file', str(CONFIG / 'ik.yaml'), '--params-file', str(CONFIG / 'fuzzy_pi.yaml'),
        *realtime, *gentle])  # fmt: skip
    try:
        with recorder(bag, ['/joint_states', '/arm_controller/commands']) as rec:
            wait_until(lambda: 'recording' in rec.output().lower(), 60.0, 'the recorder')
            time.sleep(3.0)  # the controllers are up before the robot ticks
            with realtime_sim(8.0, *realtime, *gentle, '-p', 'sim_node:payload_mass:=5.0') as sim:
                # Mid-reach: the hand moves fastest about 2-4 s into the reach.
                wait_until(lambda: '[sim_node]: sim_time=3.000' in sim.output(), 90.0, 'the reach')
                os.killpg(controllers.pgid, signal.SIGKILL)
                controllers.wait(10.0)
                wait_until(lambda: 'watchdog: no valid command' in sim.output(), 30.0, 'watchdog')
                wait_until(lambda: sim.returncode is not None, 60.0, 'the sim to finish')
                log = sim.output()
    finally:
        controllers.stop()
    assert 'halting the arm within its acceleration and jerk limits' in log, log[-2000:]
    with BagReader(bag) as reader:
        states = list(reader.messages('/joint_states'))
        last_command = max(m.publish_time for m in reader.raw(['/arm_controller/commands']))
    names = list(states[0].msg.name)
    arm = [names.index(j) for j in ARM_JOINTS]
    v = np.array([[m.msg.velocity[i] for i in arm] for m in states])
    t = np.array([m.msg.header.stamp.sec + m.msg.header.stamp.nanosec * 1e-9 for m in states])
    after = np.array([m.publish_time > last_command for m in states])
    moving = np.abs(v[np.argmax(after)]).max()
    assert moving > 0.02, f'the arm was not moving when its controllers died ({moving} rad/s)'
    halt = v[after]
    accel = np.abs(np.diff(halt, axis=0)) / np.diff(t[after])[:, None]
    assert (accel <= limits).all(), accel.max(axis=0) / limits  # as the joints measure it
    assert np.abs(halt[-50:]).max() < 0.005, halt[-1]  # at rest
