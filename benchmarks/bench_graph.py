"""The whole graph's speed (issue 7): sim seconds per wall second of the 10 s lockstep experiment,
and CPU seconds per node, for one case (``mass_fuzzy_pi``: the 5 kg tool, Fuzzy-PI).

Variants, each one real run measured in the same ``make bench`` (no number is carried over; the
default graph (1) and ``arm_controllers`` with config/realtime.yaml ``REPEATS`` runs each, made
in turn, their median shown with every run's rate: the machine's speed drifts between runs):

1. the graph as scripts/run_experiment.sh runs it: every node its own process started with
   scripts/run_node.sh and the same params files, rclpy's ``SingleThreadedExecutor`` (the
   default), the recorder (bag_record, to a temporary bag) included, as ``make demo`` has it;
   and the same without the recorder (what recording costs the loop);
2. the same graph with rclpy's experimental ``EventsExecutor`` (the controllers' parameter
   ``executor:=events``) in ik_node and fuzzy_pi_node, the processes whose callbacks it can
   call: in rclpy 7.1 it fails with ``SystemError: null argument to internal routine`` on a
   callback that takes the message info, as sim_node's command callback and bag_record's
   /clock callback do;
3. sim_node, ik_node and fuzzy_pi_node composed in one process (``graph_composed``) on one
   executor (single-threaded; events too), the recorder its own process as in (1);
4. the in-process batch runner (``fuzzypi_experiments.batch.simulate_case``, no ROS in between).

Rate = ``stop_after`` / (wall time from the sim's ``lockstep: graph complete, publishing step 0``
to its ``finished: sim_time=...`` log line), both times read from the log stamps (system clock,
ns); start-up (imports, URDF, the 4 s settle of the stance) is left out, as it is for no run of
the batch either: the batch's rate is timed around ``simulate_case``, world building included,
and its stepping alone is in the note. CPU per node = utime+stime of the node process over that same
window (/proc/<pid>/stat at step 0 and at ``finished``); the note gives the whole-life figure
(``os.wait4`` rusage, start-up included; run_node.sh execs the node so its pid is the node's).

Every run has a DDS domain of the benchmarks' range (60 + pid % 40; the ranges of every caller
are listed in fuzzypi_bringup.supervisor), stays on loopback, is bounded by timeouts (start,
stall, total) and is started and stopped by fuzzypi_bringup.supervisor as run_experiment's
graph is: SIGINT, then SIGTERM, then SIGKILL to each process group, the recorder last; a variant
that fails becomes a row with value 0 and the reason in its note, never an exception. Ratio
columns: each variant against the separate-process single-executor graph measured in the same run.
"""

from __future__ import annotations

import re
import shutil
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from fuzzypi_bringup.supervisor import Graph, NodeProcess, domain_id

from benchmarks.common import ROOT, BenchResult

RUN_NODE = ROOT / 'scripts' / 'run_node.sh'
DURATION = 10.0  # s of sim time: the paper's reach, config/experiment.yaml `duration`
PAYLOAD = 5.0  # kg: the `mass` condition
CONTROLLER = 'fuzzy_pi'
START_TIMEOUT = 60.0  # wall s from launch to step 0 (imports, URDF, settle, discovery)
STALL_TIMEOUT = 30.0  # wall s without a new sim progress line = a stuck graph
RUN_TIMEOUT = 150.0  # wall s from step 0 to the end, whatever the progress
STOP_WAIT = 5.0  # wall s per signal (SIGINT, SIGTERM, SIGKILL) when stopping a process
GOAL_GRAPH = 'graph >= 3x real time'
GOAL_BATCH = 'batch >= 10x'
GOAL_REALTIME_CONFIG = 2.0  # x real time in lockstep, with the recorder (issue "hold 250 Hz")
REPEATS = 3  # runs of each REPEATED variant, made in turn
REPEATED = ('single', 'arm_controllers_events_fifo')  # today's graph, the realtime configuration
RATE_UNIT = 'x real time'
# rcutils' default line, spelled out so the stamps are there whatever the caller's environment.
LOG_FORMAT = '[{severity}] [{time}] [{name}]: {message}'
STAMP = re.compile(r'^\[\w+\] \[(\d+\.\d+)\] \[[^\]]*\]: ')
PLANT_STEP = re.compile(r'plant step p50 ([\d.]+) ms')  # sim_node's progress line


def _control_period() -> float:
    from fuzzypi_experiments.params import node_parameters

    return float(node_parameters('sim_node', [ROOT / 'config' / 'robot.yaml'])['control_period'])


CONTROL_PERIOD = _control_period()  # s


def _params(*files: str) -> list[str]:
    args = ['--ros-args']
    for f in ('robot', *files):
        args += ['--params-file', f'config/{f}.yaml']
    return args


SIM_OVERRIDES = [
    '-p',
    f'sim_node:payload_mass:={PAYLOAD}',
    '-p',
    f'sim_node:stop_after:={DURATION}',
]
# run_experiment.sh's start condition with a recorder: it sees step 0 too.
WITH_RECORDER = ['-p', 'sim_node:lockstep_min_subscribers:=2']
CONTROLLER_OVERRIDE = ['-p', f'fuzzy_pi_node:mode:={CONTROLLER}']


@dataclass
class GraphRun:
    label: str
    ok: bool = False
    rate: float = 0.0  # sim s per wall s, step 0 -> finished
    window: float = 0.0  # wall s, step 0 -> finished
    cpu: dict[str, float] = field(default_factory=dict)  # per node over the window [s]
    cpu_total: dict[str, float] = field(default_factory=dict)  # per node, whole life [s]
    plant_step_ms: float | None = None  # the sim's own step, p50 of its last progress line
    note: str = ''

    @property
    def period_ms(self) -> float:
        return self.window / (DURATION / CONTROL_PERIOD) * 1e3


def _stamp_of(log: str, needle: str) -> float | None:
    for line in log.splitlines():
        if needle in line:
            m = STAMP.match(line)
            if m:
                return float(m.group(1))
    return None


# What every node of a benchmark graph runs with, on top of the caller's environment: a DDS
# domain of the benchmarks' range (fuzzypi_bringup.supervisor lists the ranges), loopback
# only, rcutils' log line with its stamps.
ENV: dict[str, str | None] = {
    'ROS_DOMAIN_ID': str(domain_id('bench')),
    'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST',
    'ROS_STATIC_PEERS': None,
    'RCUTILS_CONSOLE_OUTPUT_FORMAT': LOG_FORMAT,
    'RCUTILS_COLORIZED_OUTPUT': '0',
    'PYTHONUNBUFFERED': '1',
}


def _last_error(node: NodeProcess) -> str:
    lines = [ln for ln in node.output().splitlines() if ln.strip()]
    bad = [ln for ln in lines if 'Error' in ln or 'FATAL' in ln or 'ERROR' in ln]
    return (bad or lines or ['(no output)'])[-1].strip()[:200]


def run_graph(
    label: str,
    nodes: list[tuple[str, str, str, list[str], str]],
    sim: str,
    say=print,
) -> GraphRun:
    """Start ``nodes`` (name, package, executable, args, executor), the one named ``sim`` last in
    the list, wait for the sim to finish, stop everything; never raises for a failed graph."""
    result = GraphRun(label)
    work = Path(tempfile.mkdtemp(prefix='bench_graph-'))
    # Stopped as run_experiment stops its graph: the sim and the controllers, the recorder last.
    graph = Graph(
        work,
        stop_last=('recorder',),
        env=ENV,
        cwd=ROOT,
        run_node=RUN_NODE,
        stop_timeout=STOP_WAIT,
    )
    try:
        for name, pkg, exe, args, executor in nodes:
            args = [a.replace('{work}', str(work)) for a in args] + executor_args(executor)
            graph.start(name, pkg, exe, args)
        _watch(result, graph, sim, say)
    except Exception as exc:  # a benchmark reports, it does not crash
        result.ok = False
        result.note = f'{type(exc).__name__}: {exc}'
    finally:
        graph.stop()
        for p in graph:
            if p.cpu_total is not None:
                result.cpu_total[p.name] = p.cpu_total
        stubborn = [
            f'{p.name} needed {"+".join(p.signals_sent)}' for p in graph if len(p.signals_sent) > 1
        ]
        if stubborn:
            result.note += ('; ' if result.note else '') + 'stop: ' + ', '.join(stubborn)
        shutil.rmtree(work, ignore_errors=True)
    return result


def _cpu(graph: Graph) -> dict[str, float]:
    """utime + stime so far of every node [s] (its rusage once it has exited)."""
    return {p.name: c for p in graph if (c := p.cpu_seconds()) is not None}


def _watch(result: GraphRun, graph: Graph, sim_name: str, say) -> None:
    sim = graph[sim_name]
    launched = time.monotonic()
    started_at: float | None = None
    cpu0: dict[str, float] = {}
    last_progress: tuple = ()
    last_change = time.monotonic()
    while True:
        time.sleep(0.05)
        log = sim.output()
        now = time.monotonic()
        if started_at is None and 'lockstep: graph complete' in log:
            started_at = now
            cpu0 = _cpu(graph)
            say(f'[bench_graph] {result.label}: step 0 after {now - launched:.1f} s')
        progress = re.findall(r'sim_time=([0-9.]+) rtf=([0-9.]+)', log)
        if progress and progress[-1] != last_progress:
            last_progress, last_change = progress[-1], now
            say(f'[bench_graph] {result.label}: sim_time={progress[-1][0]} rtf={progress[-1][1]}')
        if 'finished: sim_time=' in log:
            cpu1 = _cpu(graph)
            sim.wait(10.0)
            if sim.cpu_total is not None:  # it exited meanwhile: its whole life, to the end
                cpu1.setdefault(sim.name, sim.cpu_total)
            t0 = _stamp_of(log, 'lockstep: graph complete')
            t1 = _stamp_of(log, 'finished: sim_time=')
            if t0 is None or t1 is None or t1 <= t0:
                result.note = 'no log stamps for step 0 / finished (RCUTILS_CONSOLE_OUTPUT_FORMAT?)'
                return
            result.window = t1 - t0
            result.rate = DURATION / result.window
            result.cpu = {n: cpu1[n] - cpu0[n] for n in cpu0 if n in cpu1}
            plant = PLANT_STEP.findall(log)
            result.plant_step_ms = float(plant[-1]) if plant else None
            result.ok = sim.returncode in (0, None)
            if not result.ok:
                result.note = f'{sim.name} exited with code {sim.returncode}'
            return
        for p in graph.exited():
            result.note = f'{p.name} exited with code {p.returncode}: {_last_error(p)}'
            if started_at is not None:
                result.note += f' (after step 0, last sim_time {_last(last_progress)})'
            else:
                result.note += ' (before step 0)'
            return
        if started_at is None and now - launched > START_TIMEOUT:
            result.note = f'no step 0 within {START_TIMEOUT:.0f} s: {_last_error(sim)}'
            return
        if started_at is not None and now - last_change > STALL_TIMEOUT:
            result.note = (
                f'no sim progress for {STALL_TIMEOUT:.0f} s (last sim_time {_last(last_progress)})'
            )
            return
        if started_at is not None and now - started_at > RUN_TIMEOUT:
            result.note = f'not finished within {RUN_TIMEOUT:.0f} s of step 0'
            return


def _median_run(runs: list[GraphRun]) -> GraphRun:
    """The run of median rate (a failed run counts as the slowest); the lower middle of an
    even count."""
    ordered = sorted(runs, key=lambda r: r.rate if r.ok else -1.0)
    return ordered[(len(ordered) - 1) // 2]


def executor_args(executor: str) -> list[str]:
    """The controllers' ``executor`` parameter, by node name, so that it beats a node section
    of config/realtime.yaml; the rules name no other node, which ignores them."""
    return ['-p', f'ik_node:executor:={executor}', '-p', f'fuzzy_pi_node:executor:={executor}']


def _last(progress: tuple) -> str:
    return progress[0] if progress else '0'


def _recorder(
    executor: str, scheduling: Sequence[str] = ()
) -> tuple[str, str, str, list[str], str]:
    args = ['--ros-args', '--params-file', 'config/bag.yaml', *scheduling]
    return (
        'recorder',
        'fuzzypi_bag',
        'bag_record',
        [*args, '-p', 'bag_record:output:={work}/bag'],
        executor,
    )


def separate_graph(sim: str, ik: str, ctl: str, rec: str | None) -> list:
    """run_experiment.sh's graph; each element's last field is its controllers' executor.
    ``rec=None``: no recorder (the sim then starts on one subscriber per state topic)."""
    sim_args = _params('sim') + SIM_OVERRIDES + (WITH_RECORDER if rec is not None else [])
    return [
        *([_recorder(rec)] if rec is not None else []),
        ('ik_node', 'fuzzypi_control', 'ik_node', _params('ik'), ik),
        (
            'fuzzy_pi_node',
            'fuzzypi_control',
            'fuzzy_pi_node',
            _params('fuzzy_pi') + CONTROLLER_OVERRIDE,
            ctl,
        ),
        ('sim_node', 'fuzzypi_sim', 'sim_node', sim_args, sim),
    ]


def arm_controllers_graph(executor: str, realtime: bool = False) -> list:
    """The controller side in one process (``arm_controllers``), the sim and the recorder apart:
    scripts/run_experiment.sh --realtime's processes, here in lockstep; ``realtime``: with its
    scheduling too (config/realtime.yaml: SCHED_FIFO, idle CPUs polling, each process's CPUs)."""
    scheduling = ['--params-file', 'config/realtime.yaml'] if realtime else []
    return [
        _recorder('single', scheduling),
        (
            'arm_controllers',
            'fuzzypi_control',
            'arm_controllers',
            _params('ik', 'fuzzy_pi') + CONTROLLER_OVERRIDE + scheduling,
            executor,
        ),
        (
            'sim_node',
            'fuzzypi_sim',
            'sim_node',
            _params('sim') + SIM_OVERRIDES + WITH_RECORDER + scheduling,
            'single',
        ),
    ]


def composed_graph(executor: str) -> list:
    args = _params('sim', 'ik', 'fuzzy_pi') + SIM_OVERRIDES + WITH_RECORDER + CONTROLLER_OVERRIDE
    return [
        _recorder('single'),
        ('composed', 'fuzzypi_bringup', 'graph_composed', args, executor),
    ]


def _batch(say=print) -> tuple[float, float, float, str]:
    """(rate incl. world building, stepping-only rate, CPU s, note) of simulate_case."""
    import yourdfpy  # noqa: F401 - a one-off import (~1 s, trimesh) is no part of a case's cost
    from fuzzypi_experiments.batch import simulate_case
    from fuzzypi_experiments.experiment import Case

    first_step: list[float] = []

    def progress(t: float) -> None:
        if not first_step:
            first_step.append(time.perf_counter())
        if round(t * 1000) % 2000 == 0:
            say(f'[bench_graph] batch: sim_time={t:.3f}')

    cpu0, t0 = time.process_time(), time.perf_counter()
    series = simulate_case(Case('mass', PAYLOAD, CONTROLLER), DURATION, progress).series
    wall, cpu = time.perf_counter() - t0, time.process_time() - cpu0
    steps = len(series.t) - 1
    stepping = (
        (steps - 250) * CONTROL_PERIOD / (time.perf_counter() - first_step[0])
        if first_step
        else 0.0
    )
    return DURATION / wall, stepping, cpu, f'{steps} steps in {wall:.1f} s'


def _plant_bound(r: GraphRun) -> list[BenchResult]:
    """The realtime configuration's floor: the sim's plant step (physics and read-out) of the
    same run, beside that run's whole lockstep step; whether the goal's step fits around it."""
    if not (r.ok and r.plant_step_ms):
        return []
    goal_ms = CONTROL_PERIOD / GOAL_REALTIME_CONFIG * 1e3
    rest = r.period_ms - r.plant_step_ms
    if r.plant_step_ms >= goal_ms:
        verdict = (
            f'the plant alone takes more than a {GOAL_REALTIME_CONFIG:g}x step '
            f'({goal_ms:.2f} ms): out of reach in this run, whatever the graph costs'
        )
    else:
        verdict = (
            f'a {GOAL_REALTIME_CONFIG:g}x step ({goal_ms:.2f} ms) leaves '
            f'{goal_ms - r.plant_step_ms:.2f} ms for the rest, which took {rest:.2f} ms here'
        )
    return [
        BenchResult(
            "graph lockstep, config/realtime.yaml: the sim's plant step p50",
            r.plant_step_ms,
            'ms',
            peer="that run's lockstep step (period)",
            peer_value=r.period_ms,
            note=(
                f'the plant alone allows {CONTROL_PERIOD * 1e3 / r.plant_step_ms:.2f}x real time; '
                f'{verdict}'
            ),
        )
    ]


def run() -> list[BenchResult]:
    say = print
    runs: dict[str, GraphRun] = {}
    variants = [
        ('single', 'SingleThreadedExecutor', separate_graph(*['single'] * 4)),
        ('no_recorder', 'single, no recorder', separate_graph(*['single'] * 3, None)),
        (
            'events_ctl',
            'EventsExecutor in ik_node + fuzzy_pi_node',
            separate_graph('single', 'events', 'events', 'single'),
        ),
        ('arm_controllers', 'arm_controllers (ik+fuzzy), single', arm_controllers_graph('single')),
        (
            'arm_controllers_events',
            'arm_controllers (ik+fuzzy), events',
            arm_controllers_graph('events'),
        ),
        (
            'arm_controllers_events_fifo',
            'arm_controllers (ik+fuzzy), events, config/realtime.yaml',
            arm_controllers_graph('events', realtime=True),
        ),
        # not with the EventsExecutor: rclpy 7.1's cannot run the sim (fuzzypi_bringup.composed)
        ('composed', 'composed sim+ik+fuzzy, single', composed_graph('single')),
    ]
    # Every variant once, then the default graph and the realtime configuration again, in turn,
    # REPEATS times in all: this shared machine's speed drifts by tens of per cent within
    # minutes, so the two compared are each shown as the median of runs made side by side.
    repeated: dict[str, list[GraphRun]] = {k: [] for k in REPEATED}
    rounds = [variants] + [[v for v in variants if v[0] in REPEATED]] * (REPEATS - 1)
    for round_ in rounds:
        for key, label, nodes in round_:
            sim = 'composed' if key.startswith('composed') else 'sim_node'
            say(f'[bench_graph] {label}: starting')
            t = time.monotonic()
            r = run_graph(label, nodes, sim, say)
            say(
                f'[bench_graph] {label}: '
                + (f'{r.rate:.2f}x real time' if r.ok else f'FAILED: {r.note}')
                + f' ({time.monotonic() - t:.1f} s)'
            )
            runs[key] = r
            if key in repeated:
                repeated[key].append(r)
    for key, rs in repeated.items():
        runs[key] = _median_run(rs)

    say('[bench_graph] batch simulate_case: starting')
    try:
        b_rate, b_step, b_cpu, b_note = _batch(say)
        b_ok = True
    except Exception as exc:  # reported, not raised
        b_rate = b_step = b_cpu = 0.0
        b_note, b_ok = f'FAILED: {type(exc).__name__}: {exc}', False
    say(f'[bench_graph] batch: {b_rate:.2f}x real time')

    base = runs['single']
    base_value = base.rate if base.ok else None

    def rate_row(key: str, name: str, extra: str = '') -> BenchResult:
        r = runs[key]
        note = f'{DURATION:g} s sim in {r.window:.2f} s wall' if r.ok else f'FAILED: {r.note}'
        if key in repeated:
            rates = ', '.join(f'{x.rate:.2f}x' if x.ok else 'failed' for x in repeated[key])
            note = f'median of {len(repeated[key])} runs in turn ({rates}); that run: {note}'
        if 'null argument to internal routine' in r.note:
            note += (
                " (rclpy 7.1's EventsExecutor cannot call a subscription callback taking the "
                "message info: sim_node's command callback and bag_record's /clock callback do)"
            )
        if r.ok and r.note:
            note += f' ({r.note})'
        if r.ok and r.window:
            note += '; CPU/wall ' + ', '.join(
                f'{n} {100 * c / r.window:.0f}%' for n, c in sorted(r.cpu.items())
            )
        if r.ok and r.plant_step_ms is not None:
            note += (
                f"; the sim's plant step p50 {r.plant_step_ms:.2f} ms of a {r.period_ms:.2f} ms "
                f'step'
            )
        return BenchResult(
            name,
            r.rate if r.ok else 0.0,
            RATE_UNIT,
            peer='graph 1 proc/node single' if key != 'single' else '',
            peer_value=base_value if key != 'single' else None,
            goal=GOAL_GRAPH,
            note=note + extra,
        )

    rows = [
        rate_row(
            'single',
            'graph lockstep, 1 process/node, SingleThreadedExecutor',
            f'; recorder included (bag_record, as make demo); case mass_{CONTROLLER}',
        ),
        rate_row(
            'no_recorder',
            'graph lockstep, 1 process/node, single, no recorder',
            '; sim_node, ik_node, fuzzy_pi_node only: what the recorder costs',
        ),
        rate_row(
            'events_ctl',
            'graph lockstep, EventsExecutor in ik+fuzzy only',
            '; sim_node and bag_record keep SingleThreadedExecutor',
        ),
        rate_row(
            'arm_controllers',
            'graph lockstep, ik+fuzzy in 1 process (arm_controllers), single',
            '; sim_node and bag_record their own processes, as run_experiment.sh --realtime',
        ),
        rate_row(
            'arm_controllers_events',
            'graph lockstep, ik+fuzzy in 1 process (arm_controllers), events',
            '; sim_node and bag_record their own processes, on SingleThreadedExecutor',
        ),
        rate_row(
            'arm_controllers_events_fifo',
            'graph lockstep, arm_controllers, events, config/realtime.yaml',
            '; sim_node and arm_controllers SCHED_FIFO 50, memory locked, idle CPUs polling',
        ),
        rate_row('composed', 'graph lockstep, sim+ik+fuzzy in 1 process, single'),
        BenchResult(
            'batch simulate_case (in process, no ROS)',
            b_rate,
            RATE_UNIT,
            peer='graph 1 proc/node single',
            peer_value=base_value,
            goal=GOAL_BATCH,
            note=(
                f'{b_note}, world building (URDF, 4 s settle) included; '
                f'stepping alone {b_step:.1f}x; CPU {b_cpu:.1f} s'
                if b_ok
                else b_note
            ),
        ),
    ]
    rows += _plant_bound(runs['arm_controllers_events_fifo'])
    # CPU per node over the lockstep window, beside the same node with the EventsExecutor.
    events = runs['events_ctl']
    for node, cpu in sorted(base.cpu.items()):
        peer = events.cpu.get(node) if events.ok else None
        rows.append(
            BenchResult(
                f'graph CPU {node} (single)',
                cpu,
                f's CPU per {DURATION:g} s sim',
                peer='same node, events_ctl run' if peer is not None else '',
                peer_value=peer,
                note=(
                    f'whole life incl. start-up {base.cpu_total.get(node, float("nan")):.1f} s'
                    + (
                        '; ratio < 1: less CPU in the events_ctl run'
                        + (
                            ' (this node on the EventsExecutor there)'
                            if node in ('ik_node', 'fuzzy_pi_node')
                            else ' (this node on SingleThreadedExecutor there too)'
                        )
                        if peer is not None
                        else ''
                    )
                ),
            )
        )
    composed = runs['composed']
    if composed.ok and 'composed' in composed.cpu:
        parts = [base.cpu.get(n) for n in ('sim_node', 'ik_node', 'fuzzy_pi_node')]
        rows.append(
            BenchResult(
                'graph CPU composed process (single)',
                composed.cpu['composed'],
                f's CPU per {DURATION:g} s sim',
                peer='sim+ik+fuzzy, separate' if None not in parts else '',
                peer_value=sum(parts) if None not in parts else None,
                note='ratio > 1: composing saves CPU',
            )
        )
    return rows


if __name__ == '__main__':
    for row in run():
        print(row)
