"""ik_node in realtime use: a command stream that stops gets one zero command, then silence."""

from __future__ import annotations

import time

import pytest
import rclpy
from graph import NodeProcess, wait_until
from test_ik_node import ARGS, Probe

pytestmark = [pytest.mark.graph, pytest.mark.timeout(120)]


def test_stopped_command_stream_gives_one_zero_then_silence():
    # A bare `-p cmd_timeout:=0.3` loses against the ik_node: section of config/ik.yaml.
    args = [*ARGS, '-p', 'ik_node:cmd_timeout:=0.3']
    rclpy.init()
    with NodeProcess('fuzzypi_control', 'ik_node', args) as node:
        probe = Probe('ik_timeout_probe')
        try:
            wait_until(probe.connected, 30.0, 'ik_node to connect')
            probe.send_state(1)
            probe.ee_at(1)
            probe.send_cmd(1, [0.0, 0.05, 0.0])
            moving = probe.next_cmd(0)
            assert any(abs(x) > 1e-6 for x in moving)
            t_last = probe.cmds[0][0]
            zero = probe.next_cmd(1, timeout=3.0)
            assert zero == [0.0] * 7
            assert probe.cmds[1][0] - t_last >= 0.3 - 0.01
            time.sleep(1.0)
            assert probe.n_cmds() == 2  # quiet afterwards
            assert node.alive()
        finally:
            probe.close()
            rclpy.try_shutdown()
