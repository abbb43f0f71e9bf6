"""The graph runner (scripts/run_experiment.sh) on its own: Ctrl-C and a crashed node stop the
whole graph and keep the bag (with --jobs 2: every graph, every bag); a slow recorder still holds
every topic from step 0; two runs at once, each in a DDS domain of its own, record whole bags
with the same messages as one run alone."""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

import pytest
from fuzzypi_bag.reader import BagReader
from fuzzypi_bag.record_core import missed_at_start
from fuzzypi_experiments.experiment import experiment_cases
from fuzzypi_experiments.replay_check import parameters_recorded_late
from graph import ROOT, RUN_EXPERIMENT, wait_until

pytestmark = [pytest.mark.graph, pytest.mark.slow]


def _our_processes(marker: str) -> list[tuple[int, str]]:
    """(pid, command line) of every live process whose environment carries ``marker``."""
    found = []
    for proc in Path('/proc').iterdir():
        if not proc.name.isdigit() or int(proc.name) == os.getpid():
            continue
        try:
            environ = (proc / 'environ').read_bytes()
            cmdline = (proc / 'cmdline').read_bytes().replace(b'\0', b' ').decode(errors='replace')
            state = (proc / 'stat').read_text().rsplit(')', 1)[1].split()[0]
        except OSError:
            continue
        if f'FUZZYPI_TEST_RUN={marker}'.encode() in environ.split(b'\0') and state != 'Z':
            found.append((int(proc.name), cmdline))
    return found


def _start(
    tmp_path: Path, duration: float, runs: tuple[str, ...] = ('mass_fuzzy_pi',), jobs: int = 1
) -> subprocess.Popen:
    only = [a for run in runs for a in ('--only', run)]
    return subprocess.Popen(
        [
            str(RUN_EXPERIMENT),
            *only,
            *('--jobs', str(jobs)),
            *('--duration', str(duration)),
            *('--bags', str(tmp_path / 'bags')),
            '--no-analysis',
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
        env={**os.environ, 'FUZZYPI_TEST_RUN': str(tmp_path)},
    )


def _wait_for_progress(tmp_path: Path, run: str = 'mass_fuzzy_pi') -> None:
    log = tmp_path / 'bags' / '.logs' / run / 'sim.log'
    wait_until(
        lambda: log.exists() and 'sim_time=1.000' in log.read_text(),
        180,
        f'the graph of {run} to simulate 1 s',
    )


def test_ctrl_c_stops_every_graph_and_keeps_the_bags(tmp_path):
    """Two runs at once (--jobs 2): Ctrl-C stops every process of both graphs, keeps both bags."""
    runs = ('mass_fuzzy_pi', 'no_mass_pi')
    proc = _start(tmp_path, 30.0, runs, jobs=2)
    for run in runs:
        _wait_for_progress(tmp_path, run)
    assert len(_our_processes(str(tmp_path))) >= 9  # the script and the four nodes of each
    os.killpg(proc.pid, signal.SIGINT)  # what Ctrl-C in the terminal sends
    out, _ = proc.communicate(timeout=120)
    assert proc.returncode == 130, out
    assert 'interrupted' in out
    time.sleep(0.5)
    assert _our_processes(str(tmp_path)) == []
    for run in runs:
        with BagReader(tmp_path / 'bags' / run) as reader:
            states = reader.topics['/fuzzy_pi/state'].count
        assert states >= 250, run  # at least the first simulated second, finalised, readable


def test_a_crashed_node_stops_the_graph(tmp_path):
    proc = _start(tmp_path, 30.0)
    _wait_for_progress(tmp_path)
    ik = [pid for pid, cmd in _our_processes(str(tmp_path)) if '/ik_node --ros-args' in cmd]
    assert ik, 'ik_node is not running'
    for pid in ik:
        os.kill(pid, signal.SIGKILL)
    out, _ = proc.communicate(timeout=120)
    assert proc.returncode == 1, out
    assert 'ik exited early' in out
    time.sleep(0.5)
    assert _our_processes(str(tmp_path)) == []
    assert (tmp_path / 'bags' / 'mass_fuzzy_pi' / 'metadata.yaml').is_file()


def test_a_slow_recorder_still_holds_every_topic_from_step_0(tmp_path):
    """run_experiment's graph with a slow recorder: it polls the graph for the topics it does
    not subscribe ahead (/torso/twist) only every 5 s. The sim's step 0 waits for the recorder's
    /joint_states subscription, which the recorder makes only once it has matched every other
    topic and received the latched parameters, so the bag is whole from step 0 and replays, in
    one run (without that gate this bag misses the first /torso/twist messages)."""
    from fuzzypi_bringup.experiment_graph import SIM, Experiment, Run, graph_nodes
    from fuzzypi_bringup.supervisor import Graph

    steps = 100
    cases, doc = experiment_cases()
    case = next(c for c in cases if c.name == 'mass_fuzzy_pi')
    topics = tuple(doc['record_topics'])
    experiment = Experiment(ROOT / 'config/experiment.yaml', cases, str(steps * 0.004), topics)
    run = Run(case, tmp_path / case.name, tmp_path / 'logs')
    nodes = graph_nodes(run, experiment)
    assert nodes[0][0] == 'recorder'
    nodes[0][3].extend(['-p', 'bag_record:discovery_period:=5.0'])
    run.log_dir.mkdir(parents=True)
    with Graph(run.log_dir, stop_last=('recorder',), cwd=ROOT) as graph:
        for name, package, executable, args in nodes:
            graph.start(name, package, executable, args)
        sim = graph[SIM]
        wait_until(lambda: not sim.alive(), 120, 'the sim to finish')
        assert sim.returncode == 0, sim.log.read_text()[-3000:]
    assert missed_at_start(run.bag) == {}
    assert parameters_recorded_late(run.bag) == []
    with BagReader(run.bag) as reader:
        counts = {name: t.count for name, t in reader.topics.items()}
    for topic in topics:
        want = 1 if topic.endswith('/effective_parameters') else steps + 1
        assert counts.get(topic) == want, (topic, counts)
    log = (run.log_dir / 'recorder.log').read_text()
    assert 'every other topic matched: subscribing /joint_states' in log, log


def _graph_domains(marker: str, logs: Path) -> dict[str, dict[str, str]]:
    """run -> node -> ROS_DOMAIN_ID of the live node processes of the runner marked ``marker``,
    each known by its log file (stdout) under ``logs/<run>/<node>.log``."""
    found: dict[str, dict[str, str]] = {}
    for pid, _ in _our_processes(marker):
        try:
            log = Path(os.readlink(f'/proc/{pid}/fd/1'))
            environ = Path(f'/proc/{pid}/environ').read_bytes().split(b'\0')
        except OSError:
            continue
        if log.parent.parent != logs or log.suffix != '.log':
            continue
        domain = next(
            (v.split(b'=', 1)[1].decode() for v in environ if v.startswith(b'ROS_DOMAIN_ID=')), ''
        )
        found.setdefault(log.parent.name, {})[log.stem] = domain
    return found


def _messages(bag: Path) -> dict[str, list[bytes]]:
    with BagReader(bag) as reader:
        by_topic: dict[str, list[bytes]] = {}
        for message in reader.raw():
            by_topic.setdefault(message.topic, []).append(message.data)
    return by_topic


def test_two_runs_at_once_each_in_its_own_domain_record_whole_identical_bags(tmp_path):
    """--jobs 2 with two short runs: while they run, every node of one graph is in one DDS
    domain and the two graphs' domains differ (the first the test run's own, the second of the
    runner's range); both bags hold every recorded topic from step 0 to the end; and the bag of
    a run made beside another holds the very bytes of the same run made alone (lockstep: the
    numbers do not depend on the wall clock)."""
    from fuzzypi_bringup.supervisor import DOMAIN_RANGES

    steps = 100
    duration = steps * 0.004
    runs = ('mass_fuzzy_pi', 'no_mass_pi')
    proc = _start(tmp_path, duration, runs, jobs=2)
    logs = tmp_path / 'bags' / '.logs'
    seen: dict[str, dict[str, str]] = {}
    while proc.poll() is None:
        for run, nodes in _graph_domains(str(tmp_path), logs).items():
            seen.setdefault(run, {}).update(nodes)
        time.sleep(0.1)
    out, _ = proc.communicate(timeout=60)
    assert proc.returncode == 0, out[-3000:]
    assert sorted(seen) == sorted(runs), seen
    domains = {}
    for run, nodes in seen.items():
        assert {'recorder', 'ik', 'controller', 'sim'} <= set(nodes), (run, nodes)
        assert len(set(nodes.values())) == 1, (run, nodes)  # one graph, one domain
        domains[run] = next(iter(nodes.values()))
    assert len(set(domains.values())) == 2, domains  # two graphs at once, two domains
    ours = os.environ['ROS_DOMAIN_ID']  # the test run's (tests/conftest.py)
    assert ours in domains.values(), domains
    other = next(d for d in domains.values() if d != ours)
    assert int(other) in DOMAIN_RANGES['run_experiment'], domains  # no test run's domain
    for run, domain in domains.items():
        assert f'[{run}] starting in ROS_DOMAIN_ID={domain}' in out, out

    _, doc = experiment_cases()
    topics = doc['record_topics']
    for run in runs:
        bag = tmp_path / 'bags' / run
        assert missed_at_start(bag) == {}, run
        assert parameters_recorded_late(bag) == [], run
        with BagReader(bag) as reader:
            counts = {name: t.count for name, t in reader.topics.items()}
        for topic in topics:
            want = 1 if topic.endswith('/effective_parameters') else steps + 1
            assert counts.get(topic) == want, (run, topic, counts)

    alone = tmp_path / 'alone'
    one = _start(alone, duration, runs[:1], jobs=1)
    out, _ = one.communicate(timeout=300)
    assert one.returncode == 0, out[-3000:]
    beside, by_itself = _messages(tmp_path / 'bags' / runs[0]), _messages(alone / 'bags' / runs[0])
    assert sorted(beside) == sorted(by_itself)
    for topic in topics:
        assert beside[topic] == by_itself[topic], topic  # bit for bit
