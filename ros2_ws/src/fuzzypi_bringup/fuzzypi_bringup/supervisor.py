"""The one process supervisor of fuzzypi: start node processes, watch them, stop them cleanly.

Used by ``run_experiment`` (``make demo``), ``benchmarks/bench_graph.py`` and the tests'
``NodeProcess`` (tests/graph.py). No rclpy import: it only starts and stops processes.

* A node is ``scripts/run_node.sh <package> <executable> [args]`` (``ros2 run`` where the CLI
  exists), in a session - and so a process group - of its own, its stdout and stderr in a log file.
  A Ctrl-C in the caller's terminal therefore does not reach it: the caller decides the order.
* Stopping is what a user's Ctrl-C does, then more: SIGINT to the process group, then SIGTERM, then
  SIGKILL, each followed by up to ``stop_timeout`` s of waiting. SIGINT first because rclpy turns
  it into a clean shutdown, while a process blocked in a wait may not act on SIGTERM at all.
* The process group is what is signalled and waited for, not one PID: run_node.sh and
  ros_wheels_bootstrapper (which re-executes each Python process once) keep the PID, but
  ``ros2 run`` starts the node as its child, and a node may start helpers of its own.
* :class:`Graph` starts several named nodes, says which one exited early and stops them in order:
  the reverse of the start order, those named in ``stop_last`` (the recorder) at the very end, so
  that it keeps everything the others sent.

DDS domains, one range per kind of caller, so that two graphs on one machine never share one
(Fast DDS maps domain d to UDP ports 7400 + 250 d + ..., which caps d at 232):

=================  ==========  =====================================================
caller             domains     rule
=================  ==========  =====================================================
scripts/env.sh     42          the default for a node started by hand
benchmarks         60..99      ``domain_id('bench')``: 60 + pid % 40
the test suite     100..199    tests/conftest.py: 100 + pid % 100
run_experiment     200..229    ``claim_domains('run_experiment', jobs)``: one per graph
                               run at once, from 200 + pid % 30 on, each locked
=================  ==========  =====================================================

Each applies only where the caller did not export ``ROS_DOMAIN_ID`` (the tests:
``FUZZYPI_TEST_DOMAIN_ID``). :func:`claim_domains` holds each domain it gives by a lock file
(``<tmp>/fuzzypi-domain-<id>.lock``, ``flock``), so that graphs run at once, by one runner or by
several, never share one.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import signal
import subprocess
import tempfile
import time
from collections.abc import Collection, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

ROOT_VARIABLE = 'FUZZYPI_ROOT'  # set by scripts/env.sh
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGKILL)
STOP_TIMEOUT = 10.0  # wall s of waiting after each stop signal
POLL = 0.05  # wall s between two looks at a process

DOMAIN_RANGES: dict[str, range] = {
    'env': range(42, 43),
    'bench': range(60, 100),
    'tests': range(100, 200),
    'run_experiment': range(200, 230),
}


class SupervisorError(RuntimeError):
    """A node process cannot be started or supervised."""


class NodeExitedError(SupervisorError):
    """A node of a graph exited while the graph still needed it."""

    def __init__(self, name: str, returncode: int | None, log: Path) -> None:
        self.name = name
        self.returncode = returncode
        self.log = log
        super().__init__(f'{name} exited early with code {returncode} (log: {log})')


def domain_id(caller: str, seed: int | None = None) -> int:
    """A DDS domain of ``caller``'s range (module docstring), chosen by ``seed`` (the pid)."""
    try:
        ids = DOMAIN_RANGES[caller]
    except KeyError:
        raise SupervisorError(
            f'no DDS domain range for {caller!r}; known: {", ".join(DOMAIN_RANGES)}'
        ) from None
    return ids[(os.getpid() if seed is None else seed) % len(ids)]


DOMAIN_LOCK = 'fuzzypi-domain-{}.lock'  # in the temp folder: held while a graph uses the domain


@dataclass
class DomainClaim:
    """DDS domains held by this process (:func:`claim_domains`) until :meth:`release` or its end."""

    ids: list[int]
    locks: list[IO[str]] = field(default_factory=list, repr=False)

    def release(self) -> None:
        for lock in self.locks:
            lock.close()  # closing the file drops its flock
        self.locks.clear()

    def __enter__(self) -> DomainClaim:
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()


def claim_domains(
    caller: str,
    count: int,
    seed: int | None = None,
    exclude: Collection[int] = (),
    lock_dir: str | os.PathLike[str] | None = None,
) -> DomainClaim:
    """``count`` DDS domains of ``caller``'s range that no other holder on this machine has, each
    held by an ``flock`` on ``<lock_dir>/fuzzypi-domain-<id>.lock`` (default: the temp folder)
    until released or this process ends, however it ends. The search starts at
    :func:`domain_id` (``seed``: the pid) and goes round the range, skipping ``exclude`` (a domain
    the caller has already, e.g. the one it was given)."""
    first = domain_id(caller, seed)  # raises for an unknown caller
    ids = DOMAIN_RANGES[caller]
    claim = DomainClaim([])
    for k in range(len(ids)):
        if len(claim.ids) >= count:
            break
        candidate = ids[(ids.index(first) + k) % len(ids)]
        if candidate in exclude:
            continue
        lock = _domain_lock(candidate, lock_dir)
        if lock is not None:
            claim.ids.append(candidate)
            claim.locks.append(lock)
    if len(claim.ids) < count:
        claim.release()
        raise SupervisorError(
            f'{count} DDS domain(s) of {ids.start}-{ids.stop - 1} wanted, {len(claim.ids)} free '
            '(the others are held by graphs running on this machine, or given)'
        )
    return claim


def claim_domain(domain: int, lock_dir: str | os.PathLike[str] | None = None) -> DomainClaim:
    """Hold the one DDS domain ``domain`` as :func:`claim_domains` holds its own (e.g. a domain a
    caller gave inside a range runners claim from, so that no runner claims it meanwhile); raises
    ``SupervisorError`` if another holder on this machine has it."""
    lock = _domain_lock(domain, lock_dir)
    if lock is None:
        raise SupervisorError(
            f'DDS domain {domain} is in use by another graph on this machine (it holds '
            f'{DOMAIN_LOCK.format(domain)}): give another ROS_DOMAIN_ID, or none'
        )
    return DomainClaim([domain], [lock])


def _domain_lock(domain: int, lock_dir: str | os.PathLike[str] | None) -> IO[str] | None:
    """The held lock file of ``domain``, or None if another holder has it."""
    folder = Path(lock_dir if lock_dir is not None else tempfile.gettempdir())
    lock = (folder / DOMAIN_LOCK.format(domain)).open('w')  # held: closing it releases
    try:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        lock.close()
        return None
    return lock


def project_root() -> Path:
    """The source checkout: ``$FUZZYPI_ROOT``, which scripts/env.sh sets."""
    root = os.environ.get(ROOT_VARIABLE)
    if not root:
        raise SupervisorError(f'{ROOT_VARIABLE} is not set: source scripts/env.sh first')
    return Path(root)


def run_node_script(root: Path | None = None) -> Path:
    """``scripts/run_node.sh`` of the checkout ``root`` (default: :func:`project_root`)."""
    script = (root or project_root()) / 'scripts' / 'run_node.sh'
    if not os.access(script, os.X_OK):
        raise SupervisorError(f'{script}: not found or not executable')
    return script


def _environment(changes: Mapping[str, str | None] | None) -> dict[str, str]:
    """os.environ with ``changes`` applied: a value sets a variable, None removes it."""
    env = dict(os.environ)
    for key, value in (changes or {}).items():
        if value is None:
            env.pop(key, None)
        else:
            env[key] = value
    return env


def _group_members(pgid: int) -> list[int]:
    """PIDs of the live (not zombie) processes of process group ``pgid``."""
    try:
        entries = os.listdir('/proc')
    except OSError:  # no procfs: ask the kernel whether the group has anyone left
        try:
            os.killpg(pgid, 0)
        except (ProcessLookupError, PermissionError):
            return []
        return [pgid]
    members = []
    for entry in entries:
        if not entry.isdigit():
            continue
        try:
            with open(f'/proc/{entry}/stat', 'rb') as f:
                fields = f.read().rsplit(b')', 1)[1].split()
        except (OSError, IndexError):
            continue  # gone meanwhile
        if fields[0] != b'Z' and int(fields[2]) == pgid:
            members.append(int(entry))
    return members


class NodeProcess:
    """One node started through scripts/run_node.sh in a process group of its own.

    Use as a context manager; leaving it stops the node (:meth:`stop`). The process is reaped
    here with ``os.wait4``, so its CPU time (:meth:`cpu_seconds`) is known after it exited too.
    """

    def __init__(
        self,
        package: str,
        executable: str,
        args: Sequence[str] = (),
        *,
        log: str | os.PathLike[str],
        name: str | None = None,
        env: Mapping[str, str | None] | None = None,
        cwd: str | os.PathLike[str] | None = None,
        run_node: str | os.PathLike[str] | None = None,
        stop_timeout: float = STOP_TIMEOUT,
        niceness: int = 0,
    ) -> None:
        self.name = name or executable
        self.package = package
        self.executable = executable
        self.args = tuple(args)
        self.log = Path(log)
        self.stop_timeout = stop_timeout
        self.signals_sent: list[str] = []  # what stopping it took, e.g. ['SIGINT']
        self.cpu_total: float | None = None  # utime + stime of its whole life, once reaped [s]
        script = Path(run_node) if run_node is not None else run_node_script()
        command = [str(script), package, executable, *self.args]
        try:
            self.log.parent.mkdir(parents=True, exist_ok=True)
            with self.log.open('wb') as out:
                self.popen = subprocess.Popen(
                    command,
                    stdin=subprocess.DEVNULL,
                    stdout=out,
                    stderr=subprocess.STDOUT,
                    env=_environment(env),
                    cwd=cwd,
                    start_new_session=True,  # its own session and process group
                    preexec_fn=(lambda: os.nice(niceness)) if niceness else None,
                )
        except OSError as exc:
            raise SupervisorError(f'cannot start {self.name} ({" ".join(command)}): {exc}') from exc

    @property
    def pid(self) -> int:
        """PID of the process started (the group leader; run_node.sh execs the node in it)."""
        return self.popen.pid

    @property
    def pgid(self) -> int:
        return self.popen.pid  # start_new_session: the leader's PID names the group

    @property
    def returncode(self) -> int | None:
        """Exit code of the process started (negative: killed by that signal), None while alive."""
        return self.poll()

    def poll(self) -> int | None:
        """Reap the process if it exited; its exit code, or None while it runs."""
        if self.popen.returncode is not None:
            return self.popen.returncode
        try:
            pid, status, usage = os.wait4(self.pid, os.WNOHANG)
        except ChildProcessError:  # reaped by someone else's Popen.wait(): nothing more to know
            return self.popen.poll()
        if pid == 0:
            return None
        self.cpu_total = usage.ru_utime + usage.ru_stime
        self.popen.returncode = os.waitstatus_to_exitcode(status)  # Popen must not reap it again
        return self.popen.returncode

    def alive(self) -> bool:
        """The process started has not exited."""
        return self.poll() is None

    def group_alive(self) -> bool:
        """Anything of its process group still runs (the process started or what it started)."""
        return self.alive() or bool(_group_members(self.pgid))

    def wait(self, timeout: float | None = None) -> int | None:
        """Wait up to ``timeout`` s (None: forever) for the process to exit; its code, or None."""
        deadline = None if timeout is None else time.monotonic() + timeout
        while (code := self.poll()) is None:
            if deadline is not None and time.monotonic() >= deadline:
                return None
            time.sleep(POLL)
        return code

    def send(self, sig: signal.Signals) -> None:
        """Send ``sig`` to the whole process group."""
        with contextlib.suppress(ProcessLookupError):
            os.killpg(self.pgid, sig)

    def stop(self, timeout: float | None = None) -> int:
        """SIGINT the process group, then SIGTERM, then SIGKILL, waiting up to ``timeout`` s
        (default ``stop_timeout``) after each until the whole group is gone; the exit code."""
        timeout = self.stop_timeout if timeout is None else timeout
        for sig in STOP_SIGNALS:
            if not self.group_alive():
                break
            self.send(sig)
            self.signals_sent.append(sig.name)
            deadline = time.monotonic() + timeout
            while self.group_alive() and time.monotonic() < deadline:
                time.sleep(POLL)
        code = self.wait()
        assert code is not None
        return code

    def output(self) -> str:
        """Everything the node wrote so far."""
        try:
            return self.log.read_text(errors='replace')
        except FileNotFoundError:
            return ''

    def cpu_seconds(self) -> float | None:
        """utime + stime so far [s]: from /proc while it runs, from its rusage once reaped."""
        if self.poll() is not None:
            return self.cpu_total
        try:
            with open(f'/proc/{self.pid}/stat', 'rb') as f:
                fields = f.read().rsplit(b')', 1)[1].split()
        except OSError:
            return None
        return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')

    def __repr__(self) -> str:
        code = self.poll()
        state = 'running' if code is None else f'exited {code}'
        return f'<NodeProcess {self.name} pid {self.pid} {state}>'

    def __enter__(self) -> NodeProcess:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


@dataclass
class Graph:
    """Named node processes started together and stopped in order.

    ``with Graph(log_dir, stop_last=('recorder',)) as graph: graph.start('sim', ...)``; leaving
    the block stops every node: the reverse of the start order, those in ``stop_last`` at the end
    (in start order). Logs: ``log_dir/<name>.log``. ``env`` changes os.environ for every node (a
    None value removes a variable), ``start(env=...)`` for one node on top of that.
    """

    log_dir: Path
    stop_last: Collection[str] = ()
    env: Mapping[str, str | None] = field(default_factory=dict)
    cwd: Path | None = None
    run_node: Path | None = None
    stop_timeout: float = STOP_TIMEOUT
    nodes: dict[str, NodeProcess] = field(default_factory=dict, init=False)

    def start(
        self,
        name: str,
        package: str,
        executable: str,
        args: Sequence[str] = (),
        *,
        env: Mapping[str, str | None] | None = None,
        niceness: int = 0,
    ) -> NodeProcess:
        """Start node ``name``: ``run_node.sh package executable args``, log ``<name>.log``;
        ``niceness`` > 0: a lower CPU priority than the graph's (a best-effort process)."""
        if name in self.nodes:
            raise SupervisorError(f'a node named {name!r} is already in this graph')
        node = NodeProcess(
            package,
            executable,
            args,
            log=Path(self.log_dir) / f'{name}.log',
            name=name,
            env={**self.env, **(env or {})},
            cwd=self.cwd,
            run_node=self.run_node,
            stop_timeout=self.stop_timeout,
            niceness=niceness,
        )
        self.nodes[name] = node
        return node

    def __getitem__(self, name: str) -> NodeProcess:
        try:
            return self.nodes[name]
        except KeyError:
            raise SupervisorError(
                f'no node {name!r} in this graph; it has {", ".join(self.nodes) or "none"}'
            ) from None

    def __iter__(self) -> Iterator[NodeProcess]:
        return iter(self.nodes.values())

    def __len__(self) -> int:
        return len(self.nodes)

    def exited(self, *, exclude: Collection[str] = ()) -> list[NodeProcess]:
        """The nodes (but those in ``exclude``) whose process has exited, in start order."""
        return [n for name, n in self.nodes.items() if name not in exclude and not n.alive()]

    def check(self, *, exclude: Collection[str] = ()) -> None:
        """Raise :class:`NodeExitedError` for the first node (but ``exclude``) that has exited."""
        for node in self.exited(exclude=exclude):
            raise NodeExitedError(node.name, node.returncode, node.log)

    def stop_order(self) -> list[str]:
        names = list(self.nodes)
        return [n for n in reversed(names) if n not in self.stop_last] + [
            n for n in names if n in self.stop_last
        ]

    def stop(self) -> dict[str, int]:
        """Stop every node in :meth:`stop_order`; their exit codes by name. Idempotent."""
        return {name: self.nodes[name].stop() for name in self.stop_order()}

    def __enter__(self) -> Graph:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()
