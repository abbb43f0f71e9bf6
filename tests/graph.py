"""Start real node processes for tests and stop them the way a user's Ctrl-C would.

Process control is :mod:`fuzzypi_experiments.supervisor`'s (the one run_experiment and the
benchmarks use); this module adds a temporary log file per node and the test helpers.
"""

from __future__ import annotations

import os
import tempfile
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from subprocess import Popen

from fuzzypi_experiments import supervisor

ROOT = Path(__file__).resolve().parents[1]
RUN_NODE = ROOT / 'scripts' / 'run_node.sh'
CONFIG = ROOT / 'config'


class NodeProcess(supervisor.NodeProcess):
    """One node started through scripts/run_node.sh, its output kept in a temporary log file.

    Use as a context manager; on exit the node gets SIGINT, then SIGTERM, then SIGKILL (its
    process group). ``env`` is added to the test's environment (a None value removes a variable).
    """

    def __init__(
        self,
        package: str,
        executable: str,
        args: Sequence[str] = (),
        *,
        env: Mapping[str, str | None] | None = None,
    ) -> None:
        fd, log = tempfile.mkstemp(prefix=f'{executable}-', suffix='.log')
        os.close(fd)  # the supervisor opens it for the node; it outlives the node, for output()
        super().__init__(
            package,
            executable,
            args,
            log=log,
            name=f'{package}/{executable}',
            env=env,
            run_node=RUN_NODE,
        )

    @property
    def proc(self) -> Popen:
        """The node's ``subprocess.Popen`` (``returncode`` is set once the node has exited)."""
        self.poll()
        return self.popen


def wait_until(
    predicate: Callable[[], bool], timeout: float, what: str, poll: float = 0.05
) -> None:
    """Poll ``predicate`` until it holds; fail the test naming ``what`` after ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return
        time.sleep(poll)
    raise AssertionError(f'timed out after {timeout:.1f} s waiting for {what}')
