"""Start real node processes for tests and stop them the way a user's Ctrl-C would."""

from __future__ import annotations

import os
import signal
import subprocess
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RUN_NODE = ROOT / 'scripts' / 'run_node.sh'
CONFIG = ROOT / 'config'


class NodeProcess:
    """One node started through scripts/run_node.sh, its output kept in a log file.

    Use as a context manager; on exit the node gets SIGINT, then SIGTERM, then SIGKILL.
    """

    def __init__(
        self,
        package: str,
        executable: str,
        args: Sequence[str] = (),
        *,
        env: dict[str, str] | None = None,
    ) -> None:
        self.name = f'{package}/{executable}'
        self.log = tempfile.NamedTemporaryFile(  # noqa: SIM115 - lives as long as the node
            'w+', prefix=f'{executable}-', suffix='.log', delete=False
        )
        self.proc = subprocess.Popen(
            [str(RUN_NODE), package, executable, *args],
            stdout=self.log,
            stderr=subprocess.STDOUT,
            env={**os.environ, **(env or {})},
            start_new_session=True,
        )

    def output(self) -> str:
        return Path(self.log.name).read_text(errors='replace')

    def alive(self) -> bool:
        return self.proc.poll() is None

    def stop(self, timeout: float = 10.0) -> int:
        """SIGINT the process group, escalate if it does not exit; return the exit code."""
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
            if self.proc.poll() is not None:
                break
            try:
                os.killpg(self.proc.pid, sig)
            except ProcessLookupError:
                break
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                continue
        return self.proc.wait()

    def __enter__(self) -> NodeProcess:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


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
