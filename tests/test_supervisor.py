"""The process supervisor (fuzzypi_bringup.supervisor) on real processes, and the runner's
graph: small Python children started through a stand-in for scripts/run_node.sh, so no ROS."""

from __future__ import annotations

import io
import signal
import sys
import textwrap
import threading
import time
from pathlib import Path

import pytest
from fuzzypi_bag.errors import BagFormatError
from fuzzypi_bag.metadata import metadata_document, write_metadata
from fuzzypi_bag.record_core import missed_at_start
from fuzzypi_bringup import run_experiment as runner
from fuzzypi_bringup import supervisor
from fuzzypi_bringup.experiment_graph import Experiment, Run, graph_nodes
from fuzzypi_bringup.run_experiment import Progress
from fuzzypi_bringup.supervisor import Graph, NodeExitedError, NodeProcess, SupervisorError
from fuzzypi_experiments.experiment import experiment_cases
from graph import ROOT, wait_until

STOP = 0.5  # s per stop signal: the children below answer at once or never

# Each child: `<package> <name>` runs children/<name>.py with the arguments that follow.
CHILDREN = {
    # Ctrl-C: a clean exit, as an rclpy node's.
    'obedient': """
        def on_int(*_):
            note('SIGINT')
            sys.exit(0)
        signal.signal(signal.SIGINT, on_int)
    """,
    # Ignores SIGINT, dies of SIGTERM.
    'stubborn': """
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    """,
    # Ignores SIGINT and SIGTERM: only SIGKILL ends it.
    'deaf': """
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
    """,
    # Exits on its own, at once, with code 3.
    'crash': """
        sys.exit(3)
    """,
    # Exits on SIGINT but leaves a child in its process group that ignores SIGINT (as `ros2 run`
    # with a node that does not stop): the group is stopped, not just the process started.
    'parent': """
        child = subprocess.Popen([sys.executable, '-c', (
            'import signal, sys, time; signal.signal(signal.SIGINT, signal.SIG_IGN); '
            'print("child up", flush=True); time.sleep(600)')])
        (Path(sys.argv[1]).parent / 'child.pid').write_text(str(child.pid))
        while 'child up' not in Path(os.environ['LOG']).read_text():
            time.sleep(0.01)
        signal.signal(signal.SIGINT, lambda *_: os._exit(0))
    """,
}
PRELUDE = """
import os, signal, subprocess, sys, time
from pathlib import Path
def note(what):
    with open(sys.argv[1], 'a') as f:
        f.write(f'{os.environ["NAME"]} {what}\\n')
"""
READY = """
print('ready', flush=True)
while True:
    time.sleep(0.05)
"""


@pytest.fixture
def run_node(tmp_path: Path) -> Path:
    """A stand-in for scripts/run_node.sh: ``<package> <child> [args]`` runs children/<child>.py."""
    children = tmp_path / 'children'
    children.mkdir()
    for name, body in CHILDREN.items():
        (children / f'{name}.py').write_text(PRELUDE + textwrap.dedent(body) + READY)
    script = tmp_path / 'run_node.sh'
    script.write_text(
        f'#!/bin/sh\nexe="$2"; shift 2\nexec "{sys.executable}" "{children}/$exe.py" "$@"\n'
    )
    script.chmod(0o755)
    return script


def _start(run_node: Path, tmp_path: Path, child: str, name: str | None = None) -> NodeProcess:
    name = name or child
    log = tmp_path / f'{name}.log'
    node = NodeProcess(
        'test',
        child,
        [str(tmp_path / 'notes')],
        log=log,
        name=name,
        env={'NAME': name, 'LOG': str(log)},
        run_node=run_node,
        stop_timeout=STOP,
    )
    _ready(node)
    return node


def _ready(node: NodeProcess) -> None:
    wait_until(lambda: 'ready' in node.output() or not node.alive(), 20, f'{node.name} ready')


def _gone(pid: int) -> bool:
    try:
        state = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()[0]
    except OSError:
        return True
    return state == 'Z'


@pytest.mark.graph
def test_sigint_is_enough_for_a_node_that_handles_it(run_node, tmp_path):
    node = _start(run_node, tmp_path, 'obedient')
    assert node.alive() and node.returncode is None
    t = time.monotonic()
    assert node.stop() == 0
    assert node.signals_sent == ['SIGINT']
    assert time.monotonic() - t < STOP
    assert (tmp_path / 'notes').read_text() == 'obedient SIGINT\n'
    assert not node.alive() and not node.group_alive()
    assert node.cpu_seconds() is not None  # from its rusage, once reaped
    assert node.stop() == 0 and node.signals_sent == ['SIGINT']  # a second stop is a no-op


@pytest.mark.graph
def test_a_node_ignoring_sigint_gets_sigterm(run_node, tmp_path):
    node = _start(run_node, tmp_path, 'stubborn')
    assert node.stop() == -signal.SIGTERM
    assert node.signals_sent == ['SIGINT', 'SIGTERM']


@pytest.mark.graph
def test_a_node_ignoring_sigint_and_sigterm_gets_sigkill(run_node, tmp_path):
    with _start(run_node, tmp_path, 'deaf') as node:
        assert node.cpu_seconds() is not None  # from /proc while it runs
    assert node.returncode == -signal.SIGKILL
    assert node.signals_sent == ['SIGINT', 'SIGTERM', 'SIGKILL']


@pytest.mark.graph
def test_the_whole_process_group_is_stopped(run_node, tmp_path):
    node = _start(run_node, tmp_path, 'parent')
    child = int((tmp_path / 'child.pid').read_text())
    assert not _gone(child)
    assert node.stop() == 0  # the process started exits on SIGINT ...
    assert node.signals_sent == ['SIGINT', 'SIGTERM']  # ... its child needed SIGTERM
    wait_until(lambda: _gone(child), 5, 'the child to be gone')
    assert not node.group_alive()


@pytest.mark.graph
def test_graph_stops_in_reverse_start_order_with_the_recorder_last(run_node, tmp_path):
    notes = tmp_path / 'notes'
    with Graph(tmp_path / 'logs', stop_last=('recorder',), run_node=run_node) as graph:
        for name in ('recorder', 'ik', 'controller', 'sim'):
            graph.start(name, 'test', 'obedient', [str(notes)], env={'NAME': name})
        for node in graph:
            _ready(node)
        assert graph.stop_order() == ['sim', 'controller', 'ik', 'recorder']
        assert graph.exited() == []
        graph.check()  # nobody died
    assert notes.read_text().split('\n')[:-1] == [
        'sim SIGINT',
        'controller SIGINT',
        'ik SIGINT',
        'recorder SIGINT',
    ]
    assert sorted(p.name for p in (tmp_path / 'logs').iterdir()) == [
        'controller.log',
        'ik.log',
        'recorder.log',
        'sim.log',
    ]
    assert all(not node.group_alive() for node in graph)
    assert graph.stop() == dict.fromkeys(['sim', 'controller', 'ik', 'recorder'], 0)


@pytest.mark.graph
def test_graph_reports_the_node_that_died_early(run_node, tmp_path):
    with Graph(tmp_path / 'logs', run_node=run_node, stop_timeout=STOP) as graph:
        graph.start('sim', 'test', 'obedient', [str(tmp_path / 'notes')], env={'NAME': 'sim'})
        ik = graph.start('ik', 'test', 'crash', [str(tmp_path / 'notes')], env={'NAME': 'ik'})
        wait_until(lambda: not ik.alive(), 20, 'the crash')
        assert [n.name for n in graph.exited()] == ['ik']
        assert graph.exited(exclude=('ik',)) == []
        with pytest.raises(NodeExitedError, match=r'^ik exited early with code 3 \(log: ') as exc:
            graph.check()
        assert (exc.value.name, exc.value.returncode) == ('ik', 3)
        assert exc.value.log == tmp_path / 'logs' / 'ik.log'
        assert graph['sim'].alive()
    assert not graph['sim'].alive()


@pytest.mark.graph
def test_graph_refuses_a_second_node_of_one_name_and_names_unknown_ones(run_node, tmp_path):
    with Graph(tmp_path / 'logs', run_node=run_node, stop_timeout=STOP) as graph:
        graph.start('a', 'test', 'crash', [str(tmp_path / 'notes')], env={'NAME': 'a'})
        with pytest.raises(SupervisorError, match="a node named 'a' is already in this graph"):
            graph.start('a', 'test', 'crash')
        with pytest.raises(SupervisorError, match="no node 'b' in this graph; it has a"):
            graph['b']


@pytest.mark.graph
def test_a_missing_run_node_script_is_a_clear_error(tmp_path):
    with pytest.raises(SupervisorError, match='cannot start x'):
        NodeProcess('p', 'x', log=tmp_path / 'x.log', run_node=tmp_path / 'nothing.sh')
    with pytest.raises(SupervisorError, match='not found or not executable'):
        supervisor.run_node_script(tmp_path)


def test_dds_domain_ranges_are_disjoint_and_valid():
    ranges = supervisor.DOMAIN_RANGES
    ids = [d for r in ranges.values() for d in r]
    assert len(ids) == len(set(ids))  # no two callers share a domain
    assert min(ids) >= 0 and max(ids) <= 232  # Fast DDS' port mapping ends at 232
    assert ranges['tests'] == range(100, 200)  # tests/conftest.py: 100 + pid % 100
    assert ranges['env'] == range(42, 43)  # scripts/env.sh's default
    for caller, r in ranges.items():
        assert {supervisor.domain_id(caller, seed) for seed in range(300)} == set(r)
    with pytest.raises(SupervisorError, match="no DDS domain range for 'demo'"):
        supervisor.domain_id('demo')


def test_run_experiment_starts_the_nodes_with_the_arguments_of_the_shell_runner(tmp_path):
    cases, doc = experiment_cases()
    case = next(c for c in cases if c.name == 'mass_fuzzy_pi_error_only')
    experiment = Experiment(ROOT / 'config/experiment.yaml', cases, '10.0', ('/clock', '/a/b'))
    run = Run(case, tmp_path / case.name, tmp_path / '.logs' / case.name)
    params = ['--ros-args', '--params-file', 'config/robot.yaml', '--params-file']
    assert graph_nodes(run, experiment) == [
        (
            'recorder',
            'fuzzypi_bag',
            'bag_record',
            [
                *('--ros-args', '--params-file', 'config/bag.yaml'),
                *('-p', f'bag_record:output:={tmp_path / case.name}'),
                *('-p', 'bag_record:topics:=[/clock,/a/b]'),
            ],
        ),
        ('ik', 'fuzzypi_control', 'ik_node', [*params, 'config/ik.yaml']),
        (
            'controller',
            'fuzzypi_control',
            'fuzzy_pi_node',
            [
                *params,
                'config/fuzzy_pi.yaml',
                *('-p', 'fuzzy_pi_node:mode:=fuzzy_pi'),
                *('-p', 'fuzzy_pi_node:momentum_input:=none'),
            ],
        ),
        (
            'sim',
            'fuzzypi_sim',
            'sim_node',
            [
                *params,
                'config/sim.yaml',
                *('-p', 'sim_node:payload_mass:=5.0'),
                *('-p', 'sim_node:stop_after:=10.0'),
                *('-p', 'sim_node:lockstep_min_subscribers:=2'),
            ],
        ),
    ]
    assert list(doc['record_topics'])  # the runner reads it as it is


def test_progress_is_the_last_complete_sim_time_line(tmp_path):
    log = tmp_path / 'sim.log'
    progress = Progress(log)
    assert progress.update() == ''  # no log yet
    log.write_text('[INFO] lockstep: graph complete, publishing step 0\n')
    assert progress.update() == ''
    with log.open('a') as f:
        f.write('[INFO] sim_time=1.000 rtf=0.7\n[INFO] sim_time=2.0')
    assert progress.update() == '1.000'  # the second line is not complete yet
    with log.open('a') as f:
        f.write('00 rtf=0.7\n')
    assert progress.update() == '2.000'


def _bag_metadata(bag: Path, custom: dict[str, str]) -> None:
    """The metadata.yaml of a finished recording with ``custom`` as its custom_data."""
    bag.mkdir(parents=True, exist_ok=True)
    doc = metadata_document(
        mcap_name=f'{bag.name}.mcap', topics=[], start_ns=0, end_ns=0, custom_data=custom
    )
    write_metadata(bag, doc)


def test_a_bag_that_missed_the_start_of_a_topic_fails_its_run_at_once(
    tmp_path, monkeypatch, capsys
):
    """The runner's check alone (the graph run is replaced by writing its metadata): a whole bag
    passes; a bag that missed the start of a topic fails the run, naming the topic, and the run
    is not started again."""
    bag = tmp_path / 'mass_fuzzy_pi'
    outcomes = [
        {'recorder': 'bag_record'},
        {'missed_before_subscription:/fuzzy_pi/state': '93', 'recorder': 'bag_record'},
    ]
    runs = []

    def graph_run(run, experiment, interrupt, stall, board):
        runs.append(run.name)
        _bag_metadata(run.bag, outcomes.pop(0))
        return True

    monkeypatch.setattr(runner, 'run_one', graph_run)
    run = Run(experiment_cases()[0][0], bag, tmp_path / 'logs')
    with pytest.raises(BagFormatError):  # no bag yet
        missed_at_start(bag)
    assert runner.run_recorded(run, None, runner.Interrupt(), 60.0)
    assert not runner.run_recorded(run, None, runner.Interrupt(), 60.0)
    assert runs == [run.name, run.name]  # one graph run each: nothing run again
    assert missed_at_start(bag) == {'/fuzzy_pi/state': 93}
    err = capsys.readouterr().err
    assert (
        'FAILED: the recorder matched the publishers of /fuzzy_pi/state (93 message(s) missed) late'
    ) in err


def test_claimed_dds_domains_are_never_shared(tmp_path):
    """Two claims (two runners, or two graphs of one) never get one domain: each domain is held
    by a lock until released; a full range is a clear error; a released domain is free again."""
    runner_range = supervisor.DOMAIN_RANGES['run_experiment']
    first = supervisor.claim_domains('run_experiment', 2, seed=29, lock_dir=tmp_path)
    assert first.ids == [229, 200]  # from 200 + 29 % 30 on, round the range
    second = supervisor.claim_domains('run_experiment', 3, seed=29, lock_dir=tmp_path)
    assert second.ids == [201, 202, 203]  # the same start: past the held ones
    rest = supervisor.claim_domains('run_experiment', 25, seed=0, lock_dir=tmp_path)
    held = [*first.ids, *second.ids, *rest.ids]
    assert sorted(held) == list(runner_range)  # every domain once, none twice
    with pytest.raises(SupervisorError, match=r'1 DDS domain\(s\) of 200-229 wanted, 0 free'):
        supervisor.claim_domains('run_experiment', 1, lock_dir=tmp_path)
    second.release()
    with supervisor.claim_domains('run_experiment', 3, seed=0, lock_dir=tmp_path) as again:
        assert again.ids == [201, 202, 203]
    assert supervisor.claim_domains(
        'run_experiment', 1, seed=2, exclude=[201, 202], lock_dir=tmp_path
    ).ids == [203]
    first.release()
    rest.release()


def test_graph_runs_at_once_get_domains_no_other_holds(monkeypatch):
    """run_experiment's domains for --jobs N: the caller's (a test run's: 100-199) for the first,
    then N - 1 of the runner's range that no one else holds; never the caller's twice, never one
    of the tests' range; --own-domain: all N claimed."""
    tests = supervisor.DOMAIN_RANGES['tests']
    runner_range = supervisor.DOMAIN_RANGES['run_experiment']
    env = {'ROS_DOMAIN_ID': '150'}
    domains, claim = runner.choose_domains(env, own=False, jobs=3)
    with claim:
        assert domains[0] == '150' and env['ROS_DOMAIN_ID'] == '150'
        assert len(set(domains)) == 3
        assert all(int(d) in runner_range for d in domains[1:])
        assert env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
        # a second runner at the same time (the same pid's pick) gets none of them
        other, other_claim = runner.choose_domains({}, own=True, jobs=2, seed=int(domains[1]) - 200)
        with other_claim:
            assert not set(other) & set(domains)
            assert not any(int(d) in tests for d in other)
    # a given domain of the runner's own range is not claimed again for the second run, and is
    # held: no other runner claims it, nor is given it, meanwhile
    given = {'ROS_DOMAIN_ID': '205'}
    domains, claim = runner.choose_domains(given, own=False, jobs=2, seed=5)
    with claim:
        assert domains[0] == '205' and domains[1] != '205'
        assert 205 in claim.ids
        other, other_claim = runner.choose_domains({}, own=True, jobs=1, seed=5)
        with other_claim:
            assert other != ['205']
        with pytest.raises(supervisor.SupervisorError, match='DDS domain 205 is in use'):
            runner.choose_domains({'ROS_DOMAIN_ID': '205'}, own=False, jobs=1)
    domains, claim = runner.choose_domains({'ROS_DOMAIN_ID': '205'}, own=False, jobs=1)
    with claim:  # released with the first claim
        assert domains == ['205']
    domains, claim = runner.choose_domains({'ROS_DOMAIN_ID': '150'}, own=True, jobs=1)
    with claim:
        assert len(domains) == 1 and int(domains[0]) in runner_range


def test_runs_at_once_never_share_a_domain(tmp_path, monkeypatch):
    """run_all with two workers: each run gets its worker's domain, two runs at work at the same
    time never hold one domain, every run is made once; a failed run lets no other start."""
    cases = experiment_cases()[0]
    runs = [Run(c, tmp_path / c.name, tmp_path / '.logs' / c.name) for c in cases]
    lock = threading.Lock()
    at_work: dict[str, str] = {}
    seen: list[tuple[str, str]] = []
    overlaps = []

    def graph_run(run, experiment, interrupt, stall, board):
        with lock:
            assert run.domain not in at_work.values(), (run, at_work)
            at_work[run.name] = run.domain
            overlaps.append(len(at_work))
            seen.append((run.name, run.domain))
        time.sleep(0.05)
        with lock:
            del at_work[run.name]
        return run.name != 'mass_pi'

    monkeypatch.setattr(runner, 'run_recorded', graph_run)
    board = runner.Board(io.StringIO())
    ok = runner.run_all(runs[:3], ['201', '202'], None, runner.Interrupt(), 60.0, board)
    assert ok
    assert sorted(n for n, _ in seen) == sorted(r.name for r in runs[:3])
    assert {d for _, d in seen} == {'201', '202'}
    assert max(overlaps) == 2  # two at once
    seen.clear()
    # runs[3] is mass_pi: it fails; the one at work beside it ends, no other starts after it
    assert not runner.run_all(runs, ['201', '202'], None, runner.Interrupt(), 60.0, board)
    names = [n for n, _ in seen]
    assert sorted(names[:4]) == sorted(r.name for r in runs[:4])
    assert len(names) in (4, 5)  # the fifth only if it was taken before mass_pi failed
    assert runs[5].name not in names


def test_the_board_shows_every_run_at_work_on_one_line():
    out = io.StringIO()
    board = runner.Board(out)
    board.show('no_mass_pi', 'sim time  1.00 / 10.0 s')
    board.show('mass_pi', 'sim time  0.00 / 10.0 s')
    drawn = out.getvalue()
    board.show('mass_pi', 'sim time  0.00 / 10.0 s')
    assert out.getvalue() == drawn  # nothing new, nothing drawn
    assert board.line() == '[no_mass_pi] sim time  1.00 / 10.0 s  [mass_pi] sim time  0.00 / 10.0 s'
    board.say('[no_mass_pi] done', finished='no_mass_pi')
    assert board.line() == '[mass_pi] sim time  0.00 / 10.0 s'
    text = out.getvalue()
    assert '\n[no_mass_pi] done\n' in text.replace('\r', '\n')
    assert text.rsplit('\r', 1)[-1].rstrip() == '[mass_pi] sim time  0.00 / 10.0 s'
