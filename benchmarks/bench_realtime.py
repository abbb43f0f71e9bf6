"""The graph against the wall clock: sim_node in realtime mode, as a real robot's driver ticks.

The paper's graph (5 kg, Fuzzy-PI, 10 s) with the sim in realtime mode, once with the recorder
and once without; the sim's own timing figures (``fuzzypi_sim.driver_core.TickTiming``, the last
``/diagnostics``-style progress line of its log): the achieved tick rate as a share of 250 Hz,
the share of ticks stepped with a stale command (no answer to the previous state), and the
latency from a state's publication to the first command after it. Goals (issue "hold 250 Hz"):
rate >= 0.99, fresh >= 99.5 %, latency p99 < 2 ms, with the recorder. Each run's peer is the
other variant, measured in the same `make bench` run.
"""

from __future__ import annotations

import os
import re
import tempfile
import time
from pathlib import Path

from benchmarks.common import ROOT, BenchResult

DURATION = 10.0
RATE_HZ = 250.0
PROGRESS = re.compile(
    r'sim_time=(?P<t>[\d.]+) .* ticks (?P<hz>[\d.]+) Hz stale=(?P<stale>\d+) latency p50 '
    r'(?P<p50>[\d.na]+) ms p99 (?P<p99>[\d.na]+) ms'
)


def _run(with_recorder: bool, say=print) -> dict:
    from fuzzypi_experiments.supervisor import Graph, domain_id

    config = ROOT / 'config'
    robot = ['--params-file', str(config / 'robot.yaml')]
    work = Path(tempfile.mkdtemp(prefix='bench_realtime-'))
    env = {'ROS_DOMAIN_ID': str(domain_id('bench', os.getpid() + with_recorder))}
    with Graph(work / 'logs', stop_last=('recorder',), env=env, cwd=ROOT) as graph:
        if with_recorder:
            graph.start('recorder', 'fuzzypi_bag', 'bag_record', [
                '--ros-args', '--params-file', str(config / 'bag.yaml'),
                '-p', f'bag_record:output:={work / "bag"}'])  # fmt: skip
        graph.start('ik', 'fuzzypi_control', 'ik_node', [
            '--ros-args', *robot, '--params-file', str(config / 'ik.yaml'),
            '-p', 'ik_node:cmd_timeout:=0.1'])  # fmt: skip
        graph.start(
            'controller',
            'fuzzypi_control',
            'fuzzy_pi_node',
            ['--ros-args', *robot, '--params-file', str(config / 'fuzzy_pi.yaml')],
        )
        time.sleep(3.0)  # the controllers discover each other before the robot starts ticking
        sim = graph.start('sim', 'fuzzypi_sim', 'sim_node', [
            '--ros-args', *robot, '--params-file', str(config / 'sim.yaml'),
            '-p', 'sim_node:mode:=realtime', '-p', 'sim_node:payload_mass:=5.0',
            '-p', f'sim_node:stop_after:={DURATION}'])  # fmt: skip
        deadline = time.monotonic() + 120.0
        while sim.alive() and time.monotonic() < deadline:
            graph.check(exclude=('sim',))
            time.sleep(0.5)
        log = sim.output()
    lines = [m for m in PROGRESS.finditer(log)]
    if not lines:
        raise RuntimeError(f'no timing line in the sim log: {log[-500:]}')
    last = lines[-1]
    ticks = float(last['t']) / 0.004
    return {
        'rate_share': float(last['hz']) / RATE_HZ,
        'fresh_share': 1.0 - int(last['stale']) / max(ticks, 1.0),
        'p50_ms': float(last['p50']),
        'p99_ms': float(last['p99']),
    }


def run() -> list[BenchResult]:
    on, off = _run(True), _run(False)
    rows = []
    for key, unit, label, goal in (
        ('rate_share', 'x of 250 Hz', 'tick rate', '>= 0.99'),
        ('fresh_share', 'x fresh', 'ticks answered in time', '>= 0.995'),
        ('p50_ms', 'ms', 'state -> command latency p50', ''),
        ('p99_ms', 'ms', 'state -> command latency p99', '< 2 ms'),
    ):
        rows.append(BenchResult(
            f'realtime graph with recorder: {label}', on[key], unit,
            'same graph without the recorder', off[key], goal,
        ))  # fmt: skip
    return rows
