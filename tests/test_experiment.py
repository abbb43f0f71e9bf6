"""The paper's experiment end to end: graph runs, bags, analysis, batch identity, clean stops."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest
import yaml
from fuzzypi_bag.reader import BagReader
from fuzzypi_experiments.batch import simulate_case
from fuzzypi_experiments.experiment import experiment_cases
from fuzzypi_experiments.runs import load_run
from graph import ROOT, run_experiment

pytestmark = [pytest.mark.graph, pytest.mark.slow]
DURATION = 1.2  # s of sim time per run: 300 control steps
METRIC_START = 0.6  # s: Table 2's window of these runs
STEPS = round(DURATION / 0.004)


@pytest.fixture(scope='module')
def short_experiment(tmp_path_factory) -> Path:
    """The paper's six runs of config/experiment.yaml (the estimated and tuned runs are other
    tests'), shortened, with the metric from 0.6 s."""
    base = tmp_path_factory.mktemp('experiment')
    experiment = yaml.safe_load((ROOT / 'config/experiment.yaml').read_text())
    experiment['duration'] = DURATION
    experiment['metric_start'] = METRIC_START
    (base / 'experiment.yaml').write_text(yaml.safe_dump(experiment))
    run_experiment(
        *('--experiment', str(base / 'experiment.yaml'), '--no-estimator', '--no-tuned'),
        *('--bags', str(base / 'bags'), '--results', str(base / 'results')),
    )
    return base


def oracle_deviation(bag: Path, metric_start: float) -> dict[str, float]:
    """Table 2's metric computed from the bag by code of its own: the mcap library's reader and
    its ROS 2 decoder (not fuzzypi_bag, not fuzzypi_experiments), plain Python sums."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    sums, n = [0.0, 0.0, 0.0], 0
    with open(next(bag.glob('*.mcap')), 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, _, _, msg in reader.iter_decoded_messages(topics=['/fuzzy_pi/state']):
            if msg.trajectory_time < metric_start - 1e-9:
                continue
            for k, axis in enumerate(msg.axes):
                sums[k] += abs(axis.desired - axis.measured)
            n += 1
    assert n > 0, bag
    return {name: total / n for name, total in zip('xyz', sums, strict=True)}


def test_every_run_is_recorded_with_no_message_lost(short_experiment):
    runs = [c.name for c in experiment_cases()[0]]
    assert len(runs) == 6  # 2 conditions x (pi, fuzzy_pi, the error-only ablation)
    for run in runs:
        bag = short_experiment / 'bags' / run
        assert (bag / 'metadata.yaml').is_file()
        with BagReader(bag) as reader:
            counts = {name: t.count for name, t in reader.topics.items()}
        # The sim publishes states 0..STEPS; every node answers each of them once.
        assert counts == dict.fromkeys(
            [
                '/clock',
                '/joint_states',
                '/imu/torso',
                '/torso/angular_momentum',
                '/torso/pose',
                '/torso/twist',
                '/ee/pose',
                '/ee/target',
                '/fuzzy_pi/cmd_vel',
                '/fuzzy_pi/state',
                '/arm_controller/commands',
            ],
            STEPS + 1,
        ) | {  # latched, once per controller node (no parameter changed during the run)
            '/ik_node/effective_parameters': 1,
            '/fuzzy_pi_node/effective_parameters': 1,
        } | {  # what Foxglove draws, derived by the recorder (experiment.yaml recorder: scene)
            '/tf': STEPS + 1,
            '/viz/markers': STEPS + 1,
            '/viz/torso_pitch': STEPS + 1,
            '/viz/ee_path': STEPS // 25 + 1,  # every 0.1 s (config/foxglove.yaml)
            '/tf_static': 1,
            '/robot_description': 1,
        }, run
        sim_log = (bag / 'logs' / 'sim.log').read_text()
        # every state answered once, the last one included
        assert f'ok={STEPS + 1}' in sim_log and 'unexpected=0' in sim_log


def test_analysis_writes_table_report_and_figures(short_experiment):
    results = short_experiment / 'results'
    table = json.loads((results / 'table2.json').read_text())
    for condition in ('no_mass', 'mass'):
        for controller in ('pi', 'fuzzy_pi', 'fuzzy_pi_error_only'):
            dev = table['ours'][condition][controller]
            bag = short_experiment / 'bags' / f'{condition}_{controller}'
            want = oracle_deviation(bag, METRIC_START)
            assert dev == pytest.approx(want, rel=1e-12, abs=0.0), (condition, controller)
    assert table['paper']['mass']['fuzzy_pi']['x'] == pytest.approx(0.02053)
    # the fuzzy runs really schedule their gains, the PI runs never do
    assert table['ours']['mass']['pi'] != table['ours']['mass']['fuzzy_pi']
    pngs = sorted(p.name for p in results.glob('*.png'))
    assert [p for p in pngs if p.startswith('fig')] == [
        'fig10_z_gains.png',
        'fig6_x_position.png',
        'fig7_y_position.png',
        'fig8_z_position.png',
        'fig9_x_gains.png',
    ]
    for png in results.glob('*.png'):
        assert png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n' and png.stat().st_size > 10_000
    report = (results / 'report.md').read_text()
    assert '| X (m) |' in report and 'Fuzzy-PI' in report
    assert 'momentum input held at ZO' in report
    # the ablation is a different controller: holding the momentum input changes the run
    assert table['ours']['mass']['fuzzy_pi'] != table['ours']['mass']['fuzzy_pi_error_only']


def test_graph_and_batch_runs_are_identical(short_experiment):
    cases = {c.name: c for c in experiment_cases()[0]}
    for case in (cases['mass_fuzzy_pi'], cases['no_mass_pi'], cases['mass_fuzzy_pi_error_only']):
        graph = load_run(short_experiment / 'bags' / case.name)
        batch = simulate_case(case, DURATION).series
        assert len(graph.t) == len(batch.t) == STEPS + 1
        for field in ('t', 'desired', 'measured', 'command', 'kp', 'ki'):
            assert np.array_equal(getattr(graph, field), getattr(batch, field)), (case, field)
        assert np.array_equal(graph.momentum, batch.momentum)


def test_every_run_replays_bit_for_bit_with_todays_code(short_experiment):
    """replay_check --exact on every bag the experiment recorded: recorded and replayed on one
    machine, today's cores give the same bits."""
    from graph import RUN_NODE

    for case in experiment_cases()[0]:
        bag = short_experiment / 'bags' / case.name
        result = subprocess.run(
            [str(RUN_NODE), 'fuzzypi_experiments', 'replay_check', '--exact', str(bag)],
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert result.returncode == 0, case.name + result.stdout + result.stderr
        assert (
            f'/arm_controller/commands: {STEPS + 1} recorded, {STEPS + 1} computed, 0 differ'
            in (result.stdout)
        )


def test_the_recorded_gains_say_which_controller_ran(short_experiment):
    """PI never schedules; the Fuzzy-PI schedules X and Z (Y fixed); the ablation schedules on
    the error alone, its momentum input held at zero while the full Fuzzy-PI's is not - read
    from the recorded states. (In these 1.2 s runs the ablation's error stays inside the ZO
    peaks, so its gains stay at ZO: it is flagged adaptive, not seen to move.)"""
    fields = {f'{g}_{a}': f'axes[{i}].{g}' for i, a in enumerate('xyz') for g in ('kp', 'ki')}
    fields |= {f'adaptive_{a}': f'axes[{i}].adaptive' for i, a in enumerate('xyz')}
    fields['s_dot'] = 'axes[0].momentum_change'
    for condition in ('no_mass', 'mass'):
        rec = {}
        for controller in ('pi', 'fuzzy_pi', 'fuzzy_pi_error_only'):
            with BagReader(short_experiment / 'bags' / f'{condition}_{controller}') as bag:
                rec[controller] = bag.arrays('/fuzzy_pi/state', fields)
        pi, fuzzy, ablation = rec['pi'], rec['fuzzy_pi'], rec['fuzzy_pi_error_only']
        for key in fields:
            if key.startswith(('kp', 'ki')):
                assert np.ptp(pi[key]) == 0.0, (condition, key)  # fixed gains
        assert not pi['adaptive_x'].any() and not pi['adaptive_z'].any()
        for key in ('kp_x', 'ki_x', 'kp_z', 'ki_z'):
            assert np.ptp(fuzzy[key]) > 1e-3, (condition, key)  # scheduled (ZO: exactly fixed)
        for run in (fuzzy, ablation):
            assert run['adaptive_x'].all() and run['adaptive_z'].all()
            assert not run['adaptive_y'].any()
            assert np.ptp(run['kp_y']) == 0.0 and np.ptp(run['ki_y']) == 0.0  # Y: fixed
        assert np.all(ablation['s_dot'] == 0.0), condition
        assert np.abs(fuzzy['s_dot']).max() > 1e-6, condition


def test_the_tuned_and_estimated_runs_come_from_the_batch_with_the_numbers_of_graph_runs(
    tmp_path,
):
    """By default run_experiment starts no graph run for the tuned, compensated and estimated
    cases: the analysis runs them in process (source ``batch``, no bags; the estimated ones with
    estimator_node's core in the loop). With --tuned-as-graph and --estimated-as-graph the same
    cases run as graphs recorded to bags, and the report made from those bags has the same
    numbers: the two reports differ by the one sentence that says where the runs came from."""
    from fuzzypi_experiments.experiment import COMPENSATED, TUNED, estimated_cases, tuned_cases
    from fuzzypi_experiments.report.common import BATCH_NOTE

    experiment = yaml.safe_load((ROOT / 'config/experiment.yaml').read_text())
    experiment.update(duration=DURATION, metric_start=METRIC_START, conditions={'mass': 5.0})
    experiment['estimator']['controllers'] = ['fuzzy_pi']
    file = tmp_path / 'experiment.yaml'
    file.write_text(yaml.safe_dump(experiment))
    paper_cases = experiment_cases(str(file))[0]
    tuned = [c.name for s in (TUNED, COMPENSATED) for c in tuned_cases(experiment, s)]
    estimated = [c.name for c in estimated_cases(paper_cases, experiment)]
    assert len(tuned) == 4 and estimated == ['mass_fuzzy_pi_estimated'], (tuned, estimated)
    bags, batch, graph = tmp_path / 'bags', tmp_path / 'batch', tmp_path / 'graph'
    common = ('--experiment', str(file), '--bags', str(bags))

    default = run_experiment(*common, '--results', str(batch))
    paper = {c.name for c in paper_cases}
    assert {p.name for p in bags.iterdir()} == paper  # no bag of a tuned or estimated run
    for name in tuned + estimated:
        assert f'[{name}] starting' not in default.stdout, name  # no graph run started
        assert f'[{name}] done: {DURATION:g} s of sim time in process' in default.stdout, name
    only = [a for name in tuned + estimated for a in ('--only', name)]
    as_graph = ('--tuned-as-graph', '--estimated-as-graph')
    run_experiment(*common, *as_graph, *only, '--results', str(graph))
    assert {p.name for p in bags.iterdir()} == paper | set(tuned) | set(estimated)

    from_batch = json.loads((batch / 'table2.json').read_text())
    from_bags = json.loads((graph / 'table2.json').read_text())
    for section in (TUNED, COMPENSATED, 'estimate'):
        assert from_batch[section]['source'] == 'batch' and from_bags[section]['source'] == 'bags'
        assert from_batch[section]['ours'] == from_bags[section]['ours'], section  # bit for bit
    for section in (TUNED, COMPENSATED):
        assert len([k for by in from_bags[section]['ours'].values() for k in by]) == 2, section
    estimate = from_bags['estimate']
    assert list(estimate['accuracy']) == estimated and estimate['ours']['mass']['fuzzy_pi']
    assert from_batch['estimate'] == {**estimate, 'source': 'batch'}  # the accuracy too
    assert from_batch['other_engines'] == from_bags['other_engines']
    report = (batch / 'report.md').read_text()
    assert report.count(BATCH_NOTE) == 3  # the fair baseline's, the compensated, the estimated
    assert report.replace('\n\n' + BATCH_NOTE, '') == (graph / 'report.md').read_text()


@pytest.mark.parametrize(
    ('run', 'option'),
    [('mass_tuned_pi', '--tuned-as-graph'), ('mass_pi_estimated', '--estimated-as-graph')],
)
def test_an_in_process_run_asked_for_by_name_needs_its_as_graph_option(tmp_path, run, option):
    result = subprocess.run(
        [str(ROOT / 'scripts/run_experiment.sh'), '--only', run, '--no-analysis'],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,
    )
    assert result.returncode == 2, result.stdout + result.stderr
    assert f'made in process by the analysis unless {option}' in result.stderr
