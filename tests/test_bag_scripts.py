"""scripts/record.sh and scripts/replay.sh: one command each, with config/bag.yaml."""

from __future__ import annotations

import os
import signal
import subprocess

import pytest
from bag_synth import run_synth
from fuzzypi_bag.reader import BagReader
from graph import ROOT, wait_until

pytestmark = [pytest.mark.graph, pytest.mark.timeout(120)]


def test_record_script_then_replay_script(tmp_path):
    out = tmp_path / 'bags' / 'run1'
    log = tmp_path / 'record.log'
    with log.open('w') as f:
        cmd = [str(ROOT / 'scripts' / 'record.sh'), str(out), '/joint_states']
        rec = subprocess.Popen(cmd, stdout=f, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        wait_until(lambda: 'recording to' in log.read_text(), 30, 'the recorder to start')
        # /ee/pose is in config/bag.yaml's topic_types but not selected: it must stay out.
        pub = run_synth('--count', '100', '--sim-time', '--wait-subs', '1', '--wait-timeout', '3',
                        '--topics', '/joint_states', '/ee/pose')  # fmt: skip
    finally:
        os.killpg(rec.pid, signal.SIGINT)
        code = rec.wait(20)
    assert code == 0, log.read_text()
    with BagReader(out) as bag:
        # config/bag.yaml puts the recorder on sim time, so /clock is recorded with the topic.
        assert sorted(bag.topics) == ['/clock', '/joint_states']
        assert bag.topics['/joint_states'].count == pub['topics']['/joint_states']['count']
    play = subprocess.run([str(ROOT / 'scripts' / 'replay.sh'), str(out), '-p', 'rate:=4.0'],
                          capture_output=True, text=True, timeout=60)  # fmt: skip
    assert play.returncode == 0, play.stderr
    assert 'published 200 messages' in play.stdout + play.stderr
