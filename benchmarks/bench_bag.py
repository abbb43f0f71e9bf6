"""Recorder and player throughput, each beside a plain rclpy peer measured in the same run.

1. Recorder: the highest rate of /joint_states-sized messages (JointState, 31 joints, ~1.6 kB,
   reliable) at which bag_record stores every message, on a ladder of publish rates. Peer:
   tests/bag_counter.py, a plain rclpy process with the same raw subscription that only counts
   (the ceiling of a Python subscriber over DDS here).
2. Player: messages/s bag_play publishes from a bag of such messages at rate 1000 (no waiting),
   beside the synthetic publisher (tests/bag_synth.py) publishing the same prebuilt bytes flat out.
Processes: real nodes over DDS on loopback, in a domain of their own.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchmarks.common import ROOT, TESTS, BenchResult

RUN_NODE = str(ROOT / 'scripts' / 'run_node.sh')
SYNTH = str(TESTS / 'bag_synth.py')
COUNTER = str(TESTS / 'bag_counter.py')
LADDER = (1000, 2000, 4000, 6000, 8000, 12000, 0)  # msg/s asked of the publisher; 0 = flat out
COUNT = 3000


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(200 + os.getpid() % 30)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    return env


def _start(cmd: list[str], env: dict) -> tuple[subprocess.Popen, Path]:
    log = Path(tempfile.mkstemp(prefix='bench_bag-', suffix='.log')[1])
    proc = subprocess.Popen(cmd, stdout=log.open('w'), stderr=subprocess.STDOUT, env=env,
                            start_new_session=True)  # fmt: skip
    return proc, log


def _stop(proc: subprocess.Popen) -> None:
    for sig in (signal.SIGINT, signal.SIGKILL):
        if proc.poll() is not None:
            return
        os.killpg(proc.pid, sig)
        try:
            proc.wait(20)
        except subprocess.TimeoutExpired:
            continue


def _synth(env: dict, *args: str) -> dict:
    with tempfile.NamedTemporaryFile('r', suffix='.json') as out:
        subprocess.run([sys.executable, SYNTH, '--topics', '/joint_states',
                        '--joints', '31', '--prebuilt', *args, '--out', out.name],
                       env=env, check=True, timeout=120, capture_output=True)  # fmt: skip
        return json.load(open(out.name))


def _trial(env: dict, rate: int, recorder: bool, folder: Path) -> tuple[float, bool]:
    """(achieved publish rate, lossless) for one rung."""
    if recorder:
        out = folder / f'rec_{rate}'
        cmd = [RUN_NODE, 'fuzzypi_bag', 'bag_record', '--ros-args', '-p', f'output:={out}',
               '-p', "topics:=['/joint_states']"]  # fmt: skip
    else:
        cmd = [sys.executable, COUNTER, '/joint_states']
    proc, log = _start(cmd, env)
    try:
        pub = _synth(env, '--count', str(COUNT), '--rate', str(rate), '--wait-subs', '1')
        time.sleep(0.5)
    finally:
        _stop(proc)
    sent = pub['topics']['/joint_states']['count']
    if recorder:
        from fuzzypi_bag.reader import BagReader

        with BagReader(out) as bag:
            got = bag.topics['/joint_states'].count if '/joint_states' in bag.topics else 0
    else:
        got = json.loads(log.read_text().strip().splitlines()[-1])['/joint_states']
    log.unlink()
    return sent / pub['wall_s'], got == sent


def _ladder(env: dict, recorder: bool, folder: Path) -> tuple[float, str]:
    best, notes = 0.0, []
    for rate in LADDER:
        achieved, ok = _trial(env, rate, recorder, folder)
        notes.append(f'{achieved:.0f}{"ok" if ok else "LOSS"}')
        if not ok:
            break
        best = max(best, achieved)
    return best, ' '.join(notes)


def _player_rate(env: dict, bag: Path) -> tuple[float, float]:
    """(player msg/s, plain publisher msg/s), each publishing to one counting subscriber."""
    counter, log = _start([sys.executable, COUNTER, '/joint_states'], env)
    try:
        proc = subprocess.run([RUN_NODE, 'fuzzypi_bag', 'bag_play', str(bag), '--ros-args',
                               '-p', 'rate:=1000.0', '-p', 'wait_for_subscribers:=1'],
                              env=env, capture_output=True, text=True, timeout=120)  # fmt: skip
        flat = _synth(env, '--count', str(COUNT), '--rate', '0', '--wait-subs', '1')
    finally:
        _stop(counter)
        log.unlink()
    match = re.search(r'\((\d+) msg/s\)', proc.stdout + proc.stderr)
    if proc.returncode != 0 or not match:
        raise RuntimeError(f'bag_play failed: {proc.stderr[-500:]}')
    return float(match.group(1)), COUNT / flat['wall_s']


def run() -> list[BenchResult]:
    env = _env()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        rec_best, rec_notes = _ladder(env, True, folder)
        peer_best, peer_notes = _ladder(env, False, folder)
        bag = next(folder.glob('rec_*'))
        player, peer_pub = _player_rate(env, bag)
    return [
        BenchResult(
            'bag_record lossless rate, JointState 31 joints', rec_best, 'msg/s',
            peer='plain rclpy raw counter', peer_value=peer_best, goal='>= 250 msg/s (graph)',
            note=f'ladder (achieved msg/s): recorder {rec_notes}; peer {peer_notes}',
        ),
        BenchResult(
            'bag_play publish rate, JointState 31 joints', player, 'msg/s',
            peer='plain rclpy publisher of the same bytes', peer_value=peer_pub,
            goal='>= 1000 msg/s', note='one raw counting subscriber; player at rate 1000',
        ),
    ]  # fmt: skip


if __name__ == '__main__':
    for r in run():
        print(r.as_dict())
