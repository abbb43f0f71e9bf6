"""The paper's experiment end to end (``make demo``, ``scripts/run_experiment.sh``).

For each condition (no payload, 5 kg tool) and each controller (pi, fuzzy_pi, and the
fuzzy_pi_error_only ablation) of config/experiment.yaml, start every node as its own process with
scripts/run_node.sh (``ros2 run`` where the ros2 CLI exists), record the run to
``bags/<condition>_<controller>/``, stop everything cleanly when the sim reaches the end of the
reach, then analyse the bags into ``results/`` (``analyze``). The controllers of the file's
``estimator`` section run once more on the estimated torso state (sim_node ``torso_state:
estimator`` and estimator_node in the graph): by default in process, by the analysis (``analyze
--estimated-runs batch``: ``batch.simulate_case`` with estimator_node's core between the sim and
the controllers, the numbers of a graph run bit for bit, tests/test_experiment.py), no bag; with
``--estimated-as-graph`` as graph runs to ``bags/<condition>_<controller>_estimated/``, the
analysis reading those bags. The file's ``tuned`` and ``compensated`` controllers (parameter
files a study wrote, ``config/tuned/``) run in every condition too: by default in process, by
the analysis (``analyze --tuned-runs batch``: :func:`fuzzypi_experiments.batch.simulate_case` on
the parameters the graph would give them, the same numbers as a lockstep graph run bit for bit,
tests/test_experiment.py), with no bag and no graph run; with ``--tuned-as-graph`` as graph runs,
``fuzzy_pi_node --params-file <file>`` after config/fuzzy_pi.yaml (and ``ik_node`` the same file
after config/ik.yaml: a family with ``ik_parameters`` has its section there), to
``bags/<condition>_<controller>/``, the analysis reading those bags. The paper's six runs are
always graph runs recorded to bags.

    run_experiment [--only <run>]... [--no-estimator] [--estimated-as-graph]
        [--no-tuned] [--tuned-as-graph] [--parity FILE|measure|none]
        [--no-analysis] [--jobs N]
        [--experiment config/experiment.yaml] [--bags bags] [--results results] [--duration S]
        [--docs DIR [--readme README.md]] [--view [--view-port PORT]] [--realtime [--load N]]
        [--engine pybullet|mujoco]

``--jobs N`` runs N graphs at once (default: the experiment file's ``jobs``, at most one per
CPU; 1 with ``--realtime`` or ``--view``), each a graph of its own processes in a DDS domain of
its own, with its own bag and logs. A lockstep run's numbers do not depend on the wall clock, so
they are the same whatever N is; only the wall time changes. The progress line shows every run at
work (``[run] sim time t / d s``, side by side).

``--realtime`` runs the same graph against the wall clock, as a real robot's driver ticks:
``sim_node`` in realtime mode, ``ik_node`` and ``fuzzy_pi_node`` in one process
(``arm_controllers``, on the executor ``config/realtime.yaml`` names), ``ik_node``'s
``cmd_timeout`` on, the recorder storing ``REALTIME_TOPICS`` only; bags to
``<bags>/realtime/<run>/``, no analysis; after each run, how it kept up by the driver's count of
ticks answered in time, from the bag (:mod:`fuzzypi_experiments.realtime_figures`), and which
ticks were stale and why.

``--load N`` (with ``--realtime``) runs N CPU hogs per CPU at normal priority beside each run,
from just before the sim starts until it stops (``python -m benchmarks.load hogs`` of the
checkout, each hog bounded in time): how the graph keeps up on a busy computer.

``--view`` also starts ``foxglove_bridge`` (package fuzzypi_viz) beside each run's graph: the live
run over the Foxglove WebSocket protocol on ws://127.0.0.1:8765 (``config/foxglove.yaml``; the
port: ``--view-port``), shown by ``config/foxglove_layout.json`` as a recorded bag is. A
``recorder:`` section with ``scene: true`` makes the recorder write the same derived topics
(``/tf``, ``/robot_description``, markers) into each bag.

Ctrl-C (or SIGTERM), or any node dying, stops the whole graph (SIGINT, then SIGTERM, then SIGKILL,
recorder last: :mod:`fuzzypi_bringup.supervisor`), leaves no process behind and keeps what was
recorded; with ``--jobs`` every graph at work. Exit code 130 after Ctrl-C, 1 after a failed run
(the runs at work then end, no other starts). In lockstep the recorder subscribes
``/joint_states`` last (``bag_record`` ``start_topic``), once it has matched every other recorded
topic's publisher and received every latched message, and the sim's step 0 waits for that
subscription: so a bag holds every topic from step 0. A run whose bag still misses the start of
a topic (``missed_before_subscription`` in its metadata) or holds a node's effective parameters
after step 0 fails, naming the topics; it is never run again. Node logs:
``bags/<run>/logs/<node>.log`` (``bags/.logs/<run>/`` while the run lasts).
``--stall-timeout`` (wall s, 60) without a new ``sim_time=`` progress line from the sim is a
stuck graph. Paths on the command line are the caller's, relative to where the caller stands; the
nodes run in the project root.

DDS: each graph run at once has a domain no other holds (:func:`choose_domains`): the caller's
``ROS_DOMAIN_ID`` for the first, unless ``--own-domain`` or none is set (scripts/run_experiment.sh
passes ``--own-domain`` when the caller exported none, before scripts/env.sh gives the variable
its default); every other one of the runner's range (200-229), locked for the runner's life
(``supervisor.claim_domains``), so that neither two graphs of this runner nor those of two
runners share one, and a test run's domain is never taken twice. Loopback unless
``ROS_AUTOMATIC_DISCOVERY_RANGE`` says otherwise.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
import traceback
from collections import deque
from collections.abc import MutableMapping, Sequence
from dataclasses import replace
from pathlib import Path
from types import FrameType
from typing import TextIO

from fuzzypi_bag.errors import BagError
from fuzzypi_bag.record_core import missed_at_start
from fuzzypi_experiments.experiment import (
    COMPENSATED,
    TUNED,
    estimated_cases,
    experiment_cases,
    tuned_cases,
)
from fuzzypi_experiments.realtime_figures import realtime_figures
from fuzzypi_experiments.replay_check import parameters_recorded_late
from fuzzypi_sim.config import ENGINES

from fuzzypi_bringup.experiment_graph import (
    REALTIME_TOPICS,
    RECORDER,
    SIM,
    Experiment,
    ExperimentError,
    Run,
    graph_nodes,
    load_experiment,
)
from fuzzypi_bringup.supervisor import (
    DOMAIN_RANGES,
    DomainClaim,
    Graph,
    NodeExitedError,
    SupervisorError,
    claim_domain,
    claim_domains,
    project_root,
    run_node_script,
)

PROG = 'run_experiment'
POLL = 0.5  # wall s between two looks at the graph
PROGRESS = re.compile(rb'sim_time=([0-9.]*)')
HOGS_MARGIN = 120.0  # wall s the CPU hogs of --load may outlive the run's sim time, at most


def start_hogs(per_cpu: int, duration: str) -> subprocess.Popen | None:
    """``--load``: the checkout's CPU hogs (benchmarks.load), bounded in time; None for 0."""
    if per_cpu <= 0:
        return None
    seconds = float(duration) + HOGS_MARGIN
    command = [sys.executable, '-m', 'benchmarks.load', 'hogs', '--per-cpu', str(per_cpu)]
    return subprocess.Popen(
        [*command, '--seconds', f'{seconds:g}'],
        cwd=project_root(), stdin=subprocess.DEVNULL, start_new_session=True,
    )  # fmt: skip


def stop_hogs(hogs: subprocess.Popen | None) -> None:
    if hogs is None or hogs.poll() is not None:
        return
    hogs.send_signal(signal.SIGTERM)  # it stops its hogs, then itself
    try:
        hogs.wait(10.0)
    except subprocess.TimeoutExpired:
        os.killpg(hogs.pid, signal.SIGKILL)
        hogs.wait(10.0)


class Interrupt:
    """SIGINT and SIGTERM, caught: the runner stops the graph itself, in its order."""

    def __init__(self) -> None:
        self.event = threading.Event()

    def install(self) -> None:
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._handle)

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        self.event.set()
        os.write(2, f'\n{PROG}: interrupted, stopping every graph\n'.encode())

    def __bool__(self) -> bool:
        return self.event.is_set()


class Progress:
    """The last ``sim_time=`` figure of the sim's log, read as the log grows."""

    def __init__(self, log: Path) -> None:
        self.log = log
        self.offset = 0
        self.rest = b''
        self.value = ''

    def update(self) -> str:
        try:
            with self.log.open('rb') as f:
                f.seek(self.offset)
                data = f.read()
        except FileNotFoundError:
            return self.value
        self.offset += len(data)
        lines, _, self.rest = (self.rest + data).rpartition(b'\n')  # complete lines only
        found = PROGRESS.findall(lines)
        if found:
            self.value = found[-1].decode()
        return self.value


class Board:
    """What the runs at work are doing, on one line redrawn in place: ``[run] sim time t / d s``
    for each, side by side in the order they started. :meth:`say` clears the line, prints a
    message (a run done or failed) and draws the line again. Safe to use from several threads."""

    def __init__(self, out: TextIO | None = None) -> None:
        self._out = out  # None: sys.stdout of the moment
        self.fields: dict[str, str] = {}
        self._width = 0
        self._lock = threading.Lock()

    @property
    def out(self) -> TextIO:
        return self._out or sys.stdout

    def show(self, name: str, text: str) -> None:
        """Run ``name`` is at ``text``; the line is drawn again only if that changed it."""
        with self._lock:
            if self.fields.get(name) != text:
                self.fields[name] = text
                self._draw()

    def say(self, text: str, *, error: bool = False, finished: str | None = None) -> None:
        """Print ``text`` on a line of its own (stderr with ``error``); ``finished``: that run
        leaves the progress line."""
        with self._lock:
            if finished is not None:
                self.fields.pop(finished, None)
            if self._width:
                self.out.write('\r' + ' ' * self._width + '\r')
                self._width = 0
                self.out.flush()
            print(text, file=sys.stderr if error else self.out, flush=True)
            self._draw()

    def line(self) -> str:
        return '  '.join(f'[{name}] {text}' for name, text in self.fields.items())

    def _draw(self) -> None:
        line = self.line()
        if line or self._width:
            self.out.write('\r' + line.ljust(self._width))
            self.out.flush()
        self._width = len(line)


BOARD = Board()


def run_one(
    run: Run,
    experiment: Experiment,
    interrupt: Interrupt,
    stall_timeout: float,
    board: Board = BOARD,
) -> bool:
    """One graph run, recorded to ``run.bag``, its nodes in DDS domain ``run.domain`` (None: the
    runner's); False (after saying why) if it failed."""
    shutil.rmtree(run.bag, ignore_errors=True)
    shutil.rmtree(run.log_dir, ignore_errors=True)
    run.log_dir.mkdir(parents=True)
    failed = ''
    env = {} if run.domain is None else {'ROS_DOMAIN_ID': run.domain}
    graph = Graph(run.log_dir, stop_last=(RECORDER,), env=env, cwd=project_root())
    hogs = None
    if run.domain is not None:
        board.say(f'[{run.name}] starting in ROS_DOMAIN_ID={run.domain}')
    try:
        for name, package, executable, args in graph_nodes(run, experiment):
            if name == SIM and experiment.realtime:  # it ticks once they are matched
                hogs = start_hogs(experiment.load, experiment.duration)
            graph.start(name, package, executable, args)
        sim = graph[SIM]
        progress = Progress(sim.log)
        last, last_change = '', time.monotonic()
        while sim.alive():
            try:
                graph.check(exclude=(SIM,))
            except NodeExitedError as exc:
                failed = f'{exc.name} exited early with code {exc.returncode}'
            if interrupt:
                failed = 'interrupted'
            t = progress.update()
            if t != last:
                last, last_change = t, time.monotonic()
            if time.monotonic() - last_change > stall_timeout:
                failed = f'no simulation progress for {stall_timeout:g} s'
            if failed:
                break
            board.show(run.name, f'sim time {float(t or 0):5.2f} / {experiment.duration} s')
            interrupt.event.wait(POLL)
        if not failed and sim.returncode != 0:
            failed = f'sim exited with code {sim.returncode}'
    except SupervisorError as exc:
        failed = str(exc)
    finally:
        stop_hogs(hogs)
        graph.stop()
        run.bag.mkdir(parents=True, exist_ok=True)  # the logs' place, even with no bag in it
        shutil.rmtree(run.bag / 'logs', ignore_errors=True)
        try:
            shutil.move(str(run.log_dir), str(run.bag / 'logs'))
        except OSError as exc:
            board.say(f'{PROG}: logs left in {run.log_dir}: {exc}', error=True)
    if failed:
        text = f'[{run.name}] FAILED: {failed} (logs: {run.bag}/logs)'
        board.say(text, error=True, finished=run.name)
        return False
    text = f'[{run.name}] done: {experiment.duration} s of sim time recorded to {run.bag}'
    board.say(text, finished=run.name)
    if experiment.realtime:
        try:
            figures = realtime_figures(run.bag)
        except (ValueError, BagError) as exc:
            board.say(f'[{run.name}] realtime figures: {exc}', error=True)
        else:
            beside = f' beside {experiment.load} CPU hog(s) per CPU' if experiment.load else ''
            board.say(f'[{run.name}] realtime{beside}: {figures.summary()}')
            board.say(f'[{run.name}] stale ticks (steps): {figures.stale_steps()}')
    return True


def run_recorded(
    run: Run, experiment: Experiment, interrupt: Interrupt, stall: float, board: Board = BOARD
) -> bool:
    """``run_one``, then the bag's check: every topic recorded from its first message and the
    nodes' effective parameters before step 0; False (after naming the topics) otherwise."""
    if not run_one(run, experiment, interrupt, stall, board):
        return False
    try:
        missed = {t: f'{n} message(s) missed' for t, n in missed_at_start(run.bag).items()}
        # A latched topic matched late is not lost but stored after step 0: replay_check
        # could not replay the run with the nodes' parameters.
        missed.update(dict.fromkeys(parameters_recorded_late(run.bag), 'stored after step 0'))
    except BagError as exc:
        board.say(f'[{run.name}] FAILED: {exc}', error=True)
        return False
    if missed:
        lost = ', '.join(f'{t} ({n})' for t, n in sorted(missed.items()))
        board.say(
            f'[{run.name}] FAILED: the recorder matched the publishers of {lost} late', error=True
        )
        return False
    return True


def run_all(
    runs: Sequence[Run],
    domains: Sequence[str],
    experiment: Experiment,
    interrupt: Interrupt,
    stall: float,
    board: Board = BOARD,
) -> bool:
    """The runs, in their order, as many at once as there are ``domains``: each worker takes the
    next run not yet started and runs it in its own domain (:func:`run_recorded`). After a failed
    run no other starts (those at work end); after an interrupt every run at work stops, keeping
    its bag. True if every run was recorded whole."""
    pending = deque(runs)
    lock = threading.Lock()
    failed = threading.Event()

    def work(domain: str) -> None:
        while not interrupt and not failed.is_set():
            with lock:
                if not pending:
                    return
                run = replace(pending.popleft(), domain=domain)
            try:
                ok = run_recorded(run, experiment, interrupt, stall, board)
            except Exception:  # a bug of ours: say it, let nothing else start
                board.say(f'[{run.name}] FAILED:\n{traceback.format_exc()}', error=True)
                ok = False
            if not ok:
                failed.set()

    workers = [
        threading.Thread(target=work, args=(domain,), name=f'run_experiment-{domain}')
        for domain in domains[: max(1, len(runs))]
    ]
    for worker in workers:
        worker.start()
    for worker in workers:
        while worker.is_alive():  # in steps: the main thread still takes Ctrl-C at once
            worker.join(POLL)
    return not failed.is_set() and not pending


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    root = project_root()
    parser = argparse.ArgumentParser(
        prog=PROG,
        description="The paper's experiment: every run of config/experiment.yaml as a graph of "
        'node processes, recorded to <bags>/<condition>_<controller>/, then analysed into '
        '<results>/. Ctrl-C or a node dying stops the graph and keeps the bag.',
    )
    parser.add_argument(
        '--only',
        action='append',
        default=[],
        metavar='RUN',
        help='run only <condition>_<controller>[_estimated] (repeatable), e.g. mass_fuzzy_pi',
    )
    parser.add_argument(
        '--no-estimator',
        dest='estimator',
        action='store_false',
        help="skip the runs on the estimated torso state (the experiment file's estimator runs)",
    )
    parser.add_argument(
        '--estimated-as-graph',
        action='store_true',
        help='run those on the estimated torso state as graph runs recorded to bags (default: in '
        'process by the analysis, the same numbers, no bags)',
    )
    parser.add_argument(
        '--no-tuned',
        dest='tuned',
        action='store_false',
        help="skip the runs of the experiment file's tuned controllers (config/tuned/)",
    )
    parser.add_argument(
        '--tuned-as-graph',
        action='store_true',
        help='run the tuned and compensated controllers as graph runs recorded to bags (default: '
        'in process by the analysis, the same numbers, no bags)',
    )
    parser.add_argument(
        '--no-analysis', dest='analysis', action='store_false', help='record only, no analyze'
    )
    parser.add_argument(
        '--parity',
        metavar='FILE|measure|none',
        help="the report's engine parity table, passed to analyze (default: analyze's, make "
        "parity's page where it is there; make demo: measure, ~25 s)",
    )
    parser.add_argument('--experiment', type=Path, default=root / 'config' / 'experiment.yaml')
    parser.add_argument('--bags', type=Path, default=root / 'bags', help='where the bags go')
    parser.add_argument('--results', type=Path, default=root / 'results', help='analysis output')
    parser.add_argument(
        '--docs',
        type=Path,
        help="also write the analysis's results pages (experiment.md, .json) into this folder",
    )
    parser.add_argument(
        '--readme',
        type=Path,
        help="with --docs: rewrite this README's generated headline block from those pages",
    )
    parser.add_argument(
        '--duration', metavar='S', help="s of sim time per run (default: the experiment's)"
    )
    parser.add_argument(
        '--view',
        action='store_true',
        help='watch each run live: foxglove_bridge on ws://127.0.0.1:8765 (config/foxglove.yaml)',
    )
    parser.add_argument(
        '--view-port', type=int, metavar='PORT', help="the bridge's port (with --view)"
    )
    parser.add_argument(
        '--stall-timeout',
        type=float,
        default=60.0,
        metavar='S',
        help='wall s without progress from the sim after which a run is stuck (default 60)',
    )
    parser.add_argument(
        '--own-domain',
        action='store_true',
        help="DDS domains of the runner's own range, whatever ROS_DOMAIN_ID says",
    )
    parser.add_argument(
        '--jobs',
        type=int,
        metavar='N',
        help="graph runs at once, each in a DDS domain of its own (default: the experiment file's "
        '`jobs`, at most one per CPU; 1 with --realtime or --view)',
    )
    parser.add_argument(
        '--engine',
        choices=ENGINES,
        help="the sim's physics engine for every run (default: config/sim.yaml's)",
    )
    parser.add_argument(
        '--realtime',
        action='store_true',
        help='the sim on the wall clock, ik_node + fuzzy_pi_node as arm_controllers, recording '
        f'{" ".join(REALTIME_TOPICS)} to <bags>/realtime/<run>/; no analysis',
    )
    parser.add_argument(
        '--load',
        type=int,
        default=0,
        metavar='N',
        help='with --realtime: N CPU hogs per CPU at normal priority beside each run',
    )
    args = parser.parse_args(argv)
    if args.load and not args.realtime:
        parser.error('--load needs --realtime (a lockstep run waits for nobody)')
    if args.load < 0:
        parser.error(f'--load must be >= 0, got {args.load}')
    if args.readme and not args.docs:
        parser.error('--readme needs --docs (the headline is made from the results pages)')
    if args.tuned_as_graph and not args.tuned:
        parser.error('--tuned-as-graph and --no-tuned: the tuned runs either run as graphs or not')
    if args.jobs is not None and args.jobs < 1:
        parser.error(f'--jobs must be >= 1, got {args.jobs}')
    if args.jobs is not None and args.jobs > 1 and (args.realtime or args.view):
        parser.error(
            '--jobs > 1 runs lockstep graphs only: a --realtime run keeps the wall clock only '
            'with the CPUs to itself, and --view has one bridge port'
        )
    for key in ('experiment', 'bags', 'results', 'docs', 'readme'):  # the caller's paths
        if getattr(args, key) is not None:
            setattr(args, key, getattr(args, key).resolve())
    return args


def in_process_runs(file: Path) -> dict[str, str]:
    """The experiment file's runs made in process by default, each with the option that makes
    it a graph run instead: the estimated, tuned and compensated ones."""
    cases, doc = experiment_cases(str(file))
    runs = {c.name: '--estimated-as-graph' for c in estimated_cases(cases, doc)}
    tuned = (c for section in (TUNED, COMPENSATED) for c in tuned_cases(doc, section))
    return runs | {c.name: '--tuned-as-graph' for c in tuned}


def cpu_count() -> int:
    """The CPUs this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def resolve_jobs(asked: int | None, experiment: Experiment, runs: int) -> int:
    """Graph runs at once: ``--jobs`` as asked, else the experiment file's ``jobs`` capped at one
    per CPU (1 for --realtime or --view); never more than there are runs."""
    if asked is not None:
        jobs = asked
    elif experiment.realtime or experiment.view:
        jobs = 1
    else:
        jobs = min(experiment.jobs, cpu_count())
    return max(1, min(jobs, runs))


def choose_domains(
    env: MutableMapping[str, str], own: bool, jobs: int, seed: int | None = None
) -> tuple[list[str], DomainClaim]:
    """A DDS domain for each of the ``jobs`` graphs at once, no two alike: the caller's
    ``ROS_DOMAIN_ID`` for the first unless ``own`` or none is set; the others (all of them with
    ``own``) claimed from the runner's range, each held by a lock until the claim is released or
    the runner ends (:func:`supervisor.claim_domains`), so no other runner takes one of them. A
    domain the caller gave (e.g. a test run's) is never claimed again; one inside the runner's
    range is held as well (another runner's graph there: refused, by name). Sets ``env``'s
    ``ROS_DOMAIN_ID`` to the first; loopback unless the caller chose."""
    given = None if own else (env.get('ROS_DOMAIN_ID') or None)
    fixed = [] if given is None else [given]
    exclude = [int(given)] if given is not None and given.isdigit() else []
    held = DomainClaim([])
    if exclude and exclude[0] in DOMAIN_RANGES['run_experiment']:
        held = claim_domain(exclude[0])
    try:
        claim = claim_domains('run_experiment', jobs - len(fixed), seed=seed, exclude=exclude)
    except SupervisorError:
        held.release()
        raise
    domains = [*fixed, *map(str, claim.ids)]
    claim = DomainClaim(held.ids + claim.ids, held.locks + claim.locks)
    env['ROS_DOMAIN_ID'] = domains[0]
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    return domains, claim


def main(argv: Sequence[str] | None = None) -> int:
    interrupt = Interrupt()
    interrupt.install()
    try:
        args = parse_args(argv)
        # --realtime has no analysis to make them in: its tuned runs are graph runs, as ever
        as_graph = args.tuned and (args.tuned_as_graph or args.realtime)
        estimated = args.estimator and (args.estimated_as_graph or args.realtime)
        experiment = load_experiment(args.experiment, args.duration, estimated, as_graph)
        if args.view_port is not None and not 0 < args.view_port < 65536:
            raise ExperimentError(f'--view-port must be 1..65535, got {args.view_port}')
        experiment = replace(
            experiment,
            view=args.view,
            view_port=args.view_port,
            realtime=args.realtime,
            load=args.load,
            engine=args.engine,
        )
        if args.realtime:
            args.bags, args.analysis = args.bags / 'realtime', False
        stall_timeout = args.stall_timeout
        if not stall_timeout > 0:  # NaN too
            raise ExperimentError(f'--stall-timeout must be > 0 s, got {stall_timeout}')
        names = [c.name for c in experiment.cases]
        unknown = [n for n in args.only if n not in names]
        in_process = in_process_runs(args.experiment) if unknown else {}
        if unknown and set(unknown) <= set(in_process):
            flags = sorted({in_process[n] for n in unknown})
            raise ExperimentError(
                f'--only {", ".join(unknown)}: made in process by the analysis unless '
                f'{" / ".join(flags)} asks for its graph run'
            )
        if unknown:
            raise ExperimentError(
                f'--only {", ".join(unknown)}: no such run; the runs are {", ".join(names)}'
            )
        run_node = run_node_script()
        runs = [
            Run(case, args.bags / case.name, args.bags / '.logs' / case.name)
            for case in experiment.cases
            if not args.only or case.name in args.only
        ]
        jobs = resolve_jobs(args.jobs, experiment, len(runs))
        domains, claim = choose_domains(os.environ, args.own_domain, jobs)
    except (ExperimentError, SupervisorError) as exc:
        print(f'{PROG}: {exc}', file=sys.stderr)
        return 2
    at_once = f' (one per graph run at once: --jobs {jobs})' if jobs > 1 else ''
    print(
        f'{PROG}: ROS_DOMAIN_ID={",".join(domains)}{at_once}, '
        f'ROS_AUTOMATIC_DISCOVERY_RANGE={os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"]}',
        flush=True,
    )

    start = time.monotonic()
    with claim:  # the domains stay ours until every graph has stopped
        ok = run_all(runs, domains, experiment, interrupt, stall_timeout)
    with contextlib.suppress(OSError):  # not there, or holds something we did not put there
        (args.bags / '.logs').rmdir()
    print(f'{PROG}: graph runs took {time.monotonic() - start:.0f} s', flush=True)
    if interrupt:
        return 130
    if not ok:
        return 1
    if args.analysis:
        if not as_graph and args.tuned:
            print(
                f'{PROG}: the tuned and compensated runs: in process by the analysis (the '
                'numbers of a graph run, no bags; --tuned-as-graph records them)',
                flush=True,
            )
        if not estimated and args.estimator:
            print(
                f'{PROG}: the runs on the estimated torso state: in process by the analysis '
                '(the numbers of a graph run, no bags; --estimated-as-graph records them)',
                flush=True,
            )
        command = [str(run_node), 'fuzzypi_experiments', 'analyze', '--bags', str(args.bags)]
        command += ['--out', str(args.results), '--experiment', str(args.experiment)]
        estimated_runs = 'bags' if estimated else 'batch' if args.estimator else 'none'
        command += ['--estimated-runs', estimated_runs]
        tuned_runs = 'bags' if as_graph else 'batch' if args.tuned else 'none'
        command += ['--tuned-runs', tuned_runs]
        command += ['--duration', str(experiment.duration)]  # the graph runs' own
        command += ['--jobs', str(args.jobs)] if args.jobs else []  # of its in-process runs
        command += ['--parity', args.parity] if args.parity else []
        command += ['--docs', str(args.docs)] if args.docs else []
        command += ['--readme', str(args.readme)] if args.readme else []
        command += ['--bags-engine', args.engine] if args.engine else []  # what recorded them
        if subprocess.run(command, cwd=project_root(), check=False).returncode != 0:
            return 130 if interrupt else 1
    return 0


if __name__ == '__main__':
    sys.exit(main())
