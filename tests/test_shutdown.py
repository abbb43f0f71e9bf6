"""Ctrl-C is a clean stop: exit code 0 and no traceback, even when it lands in a tick.

A node started in the background by a shell script (``scripts/run_node.sh ... &``) inherits
SIGINT ignored; rclpy's own handler still shuts the context down at once, without a
KeyboardInterrupt, and a realtime driver's tick that was publishing then failed ("publisher's
context is invalid"). Measured before the fix: 3 of 4 SIGINTs 7 s into a realtime sim_node
started so ended with exit code 1 and that traceback.
"""

from __future__ import annotations

import os
import signal
import subprocess
import tempfile
import time

import pytest
from graph import ROOT, RUN_NODE

pytestmark = pytest.mark.graph

DRIVER = [
    '--ros-args', '--params-file', 'config/robot.yaml', '--params-file', 'config/sim.yaml',
    '-p', 'sim_node:mode:=realtime',
]  # fmt: skip


def _as_a_background_job() -> None:
    os.setsid()
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # what a non-interactive shell does for `&`


@pytest.mark.parametrize('attempt', range(3))
def test_sigint_to_a_ticking_realtime_driver_exits_0_without_a_traceback(attempt):
    with tempfile.TemporaryFile() as log:
        proc = subprocess.Popen(
            [str(RUN_NODE), 'fuzzypi_sim', 'sim_node', *DRIVER],
            stdout=log,
            stderr=subprocess.STDOUT,
            cwd=ROOT,
            preexec_fn=_as_a_background_job,
        )
        try:
            deadline = time.monotonic() + 60
            while b'sim_time=' not in _read(log) and time.monotonic() < deadline:
                time.sleep(0.05)
            assert b'sim_time=' in _read(log), 'the driver never ticked'
            proc.send_signal(signal.SIGINT)
            code = proc.wait(timeout=30)
        finally:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
        output = _read(log).decode(errors='replace')
    assert code == 0, output[-3000:]
    assert 'Traceback' not in output


def _read(log) -> bytes:
    log.seek(0)
    return log.read()
