"""The study: statistics against known answers, knobs, the study file's checks, and the quick
study end to end - on a process pool and on a Dask LocalCluster (same numbers), and interrupted
then resumed (no finished trial or run repeated, the same trials as without the interruption),
and its pages for the docs (--docs).
"""

from __future__ import annotations

import json
import os
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml
from fuzzypi_experiments.results_pages import git_commit
from fuzzypi_studies import (
    cli,
    docs_page,
    executors,
    jobs,
    selection,
    study_file,
    trial_controller,
    tuning,
)
from fuzzypi_studies import paired_statistics as ps
from fuzzypi_studies.result import StudyResult

ROOT = Path(__file__).resolve().parents[1]
STUDY = ROOT / 'config' / 'studies' / 'default.yaml'
FAMILIES = ['pi', 'fuzzy_pi']  # a quick study of two families: a PI and a fuzzy one


# ------------------------------------------------------------------------------ statistics
def test_verdict_reads_the_interval_of_a_difference():
    assert ps.verdict(-0.3, -0.1) == ps.BETTER
    assert ps.verdict(0.1, 0.3) == ps.WORSE
    assert ps.verdict(-0.1, 0.2) == ps.NO_DIFFERENCE
    assert ps.verdict(0.0, 0.0) == ps.NO_DIFFERENCE  # identical controllers


@pytest.mark.parametrize(
    ('shift', 'expected'),
    [(-0.5, ps.BETTER), (0.5, ps.WORSE), (0.0, ps.NO_DIFFERENCE)],
)
def test_paired_difference_finds_the_known_answer(shift, expected):
    """Synthetic paired data whose answer is known: a = b + shift + noise that cancels in pairs
    (0.1 sd), on top of a scenario effect 10x larger that pairing removes."""
    rng = np.random.default_rng(3)
    groups = np.repeat(['s1', 's2', 's3'], 5)
    scenario = np.repeat([1.0, 5.0, 9.0], 5)
    b = scenario + rng.normal(0, 1.0, 15)
    a = b + shift + rng.normal(0, 0.1, 15)
    d = ps.paired_difference(a, b, groups, 4000, 1)
    assert d['verdict'] == expected, d
    assert d['lo'] <= d['mean'] <= d['hi']
    assert d['groups'] == 3


def test_bootstrap_interval_covers_the_true_mean_about_95_percent():
    """The stratified interval on 400 synthetic data sets shaped like the study's test set
    (3 scenarios x 5 seeds, normal, known mean) covers the truth close to 95 % of the time (the
    uncorrected percentile bootstrap, too narrow on 5 seeds, falls below this bound)."""
    rng = np.random.default_rng(7)
    means = np.array([0.0, 2.0, -1.0])
    truth = means.mean()
    groups = np.repeat(['a', 'b', 'c'], 5)
    hits = 0
    for k in range(400):
        values = np.repeat(means, 5) + rng.normal(0, 1.0, 15)
        st = ps.mean_interval(values, groups, 1000, k)
        hits += st['lo'] <= truth <= st['hi']
    assert 0.89 <= hits / 400 <= 0.98, hits


def test_share_of_a_gain():
    groups = ['s'] * 6
    c = np.array([3.0, 3.1, 2.9, 3.0, 3.05, 2.95])  # the reference (PI)
    b = c - 1.0  # one step better (error-only)
    a = c - 2.0  # two steps better (full)
    s = ps.share(a, b, c, groups, 2000, 0)
    assert s is not None and s['share'] == pytest.approx(0.5)
    assert s['lo'] <= 0.5 <= s['hi']
    assert ps.share(c, b, a, groups, 2000, 0) is None  # c is worse than a: no gain to share


# ---------------------------------------------------------------------------- knobs, file
def test_knobs_keep_the_rules_consistent_and_spread_2_is_the_paper_file():
    from fuzzypi_control.config import controller_config, fuzzy_pi_parameters, read_documents
    from fuzzypi_experiments.params import node_parameters

    cfg = study_file.load_study(STUDY)
    rules_file = yaml.safe_load((ROOT / 'config' / 'fuzzy_rules.yaml').read_text())
    fuzzy = cfg.families['fuzzy_pi']
    _, text = trial_controller.controller(fuzzy, {'spread': 2.0})
    assert yaml.safe_load(text)['outputs'] == rules_file['outputs']

    values = {'kp_x': 2.5, 'ki_z': 0.8, 'spread': 3.0, 'universe_s_dot': 1e-3, 's_dot_filter': 0}
    params, text = trial_controller.controller(fuzzy, values)
    rules = yaml.safe_load(text)
    assert rules['outputs']['kp_x'] == pytest.approx([2.5 / 3, (2.5 / 3 + 2.5) / 2, 2.5, 5, 7.5])
    assert rules['outputs']['ki_z'][2] == 0.8 and params['ki'][2] == 0.8
    assert params['kp'] == [2.5, 1.0, 1.0]  # Y and the untouched Z keep the paper's gains
    assert rules['inputs']['s_dot'] == {
        'signal': 'momentum_change', 'filter_time_constant': 0.0, 'universe': [-1e-3, 1e-3]
    }  # fmt: skip
    ctl = node_parameters('fuzzy_pi_node', trial_controller.FUZZY_PI_FILES, params)
    documents = {**read_documents(fuzzy_pi_parameters(ctl)), 'rules_path': text}
    controller_config(fuzzy_pi_parameters(ctl), documents)  # the ZO rule holds: no error

    pi_params, pi_rules = trial_controller.controller(
        cfg.families['pi_ff'], {'kp_z': 3.0, 'ki_x': 0.5}
    )
    assert pi_rules is None and pi_params['feedforward'] is True
    assert pi_params['kp'] == [1.0, 1.0, 3.0] and pi_params['ki'] == [0.5, 0.3, 0.5]


def test_pareto_front_and_the_choice_of_several_objectives(tmp_path):
    points = [(1.0, 5.0), (2.0, 2.0), (3.0, 3.0), (5.0, 1.0), (2.0, 2.0)]
    assert selection.pareto_front(points) == [0, 1, 3, 4]  # (3, 3) is dominated by (2, 2)

    def two_objectives(doc):
        doc['objectives'] = {
            'tracking': {'err_x_rms': 100.0, 'err_z_rms': 100.0},
            'smoothness': {'rms_joint_jerk': 0.05},
        }
        doc['select'] = {'tracking': 1.0, 'smoothness': 3.0}

    cfg = study_file.load_study(_write(tmp_path, two_objectives))
    assert cfg.multi and type(tuning.sampler_for_round(cfg, 0)).__name__ == 'NSGAIISampler'
    rows = [{'number': i, 'values': list(v), 'feasible': i != 2} for i, v in enumerate(points)] + [
        {'number': 9, 'values': [0.1, 0.1], 'feasible': False}
    ]  # infeasible: never chosen
    assert selection.choose_best(cfg, rows)['number'] == 1  # 2 + 3 * 2 = 8 beats 16 and 8 (later)
    assert cfg.score({'err_x_rms': 0.01, 'err_z_rms': 0.02, 'rms_joint_jerk': 20.0}) == (
        pytest.approx(3.0 + 3.0 * 1.0)
    )
    with pytest.raises(study_file.StudyError, match='select'):
        study_file.load_study(_write(tmp_path, lambda d: (two_objectives(d), d.pop('select'))))


def test_a_study_extends_another_and_a_null_removes_a_key():
    ideal = study_file.load_study(ROOT / 'config' / 'studies' / 'ideal.yaml')
    default = study_file.load_study(STUDY)
    assert ideal.name == 'ideal' and ideal.realism == {} and default.realism
    assert ideal.families == default.families and ideal.test == default.test
    assert (ideal.seed, ideal.trials, ideal.objectives) == (
        default.seed, default.trials, default.objectives
    )  # fmt: skip


def test_push_response_reads_a_study_files_realism_as_the_study_does():
    from fuzzypi_experiments.push_response import study_realism

    for name in ('default.yaml', 'ideal.yaml'):  # ideal extends default, its realism null
        path = ROOT / 'config' / 'studies' / name
        assert study_realism(path) == study_file.load_study(path).realism, name
    assert study_realism(STUDY)  # not trivially equal: the default study has realism


def _write(tmp_path: Path, mutate) -> Path:
    doc = yaml.safe_load(STUDY.read_text())
    mutate(doc)
    path = tmp_path / 'study.yaml'
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


@pytest.mark.parametrize(
    ('mutate', 'needle'),
    [
        (lambda d: d['families']['pi']['search'].update(kp_q={'low': 1, 'high': 2}), 'kp_q'),
        (lambda d: d['objectives']['cost'].update(err_w_rms=1.0), 'err_w_rms: not a run metric'),
        (lambda d: d['families']['pi']['search'].update(spread={'low': 1, 'high': 2}), 'spread'),
        (lambda d: d['families']['pi'].update(parameters={'gain': 1}), "['gain']"),
        (lambda d: d['budget'].pop('trials'), 'budget.trials: missing'),
        (lambda d: d['families']['pi']['search'].update(kp_x={'low': 2, 'high': 1}), 'kp_x'),
        (lambda d: d['comparisons'].append({'a': 'pi', 'c': 'x'}), 'comparisons[10]'),
        (lambda d: d.update(replicates=0), 'replicates: expected a whole number >= 1'),
        (lambda d: d['budget'].update(checkpoints=[8, 32]), 'budget.checkpoints'),
        (lambda d: d['budget'].update(checkpoints=[8, 4]), 'budget.checkpoints'),
        (lambda d: d.update(pareto={'reference': {'cost': 1.0}}), 'exactly two objectives'),
    ],
)
def test_a_bad_study_file_is_refused_naming_the_key(tmp_path, mutate, needle):
    with pytest.raises(study_file.StudyError, match=None) as err:
        study_file.load_study(_write(tmp_path, mutate))
    assert needle in str(err.value)


def test_replicates_have_seeds_of_their_own_and_the_first_is_the_studys(tmp_path):
    cfg = study_file.load_study(_write(tmp_path, lambda d: d.update(replicates=4)))
    seeds = [cfg.replicate_seed(r) for r in range(cfg.replicates)]
    assert seeds[0] == cfg.seed == study_file.load_study(STUDY).seed  # one replicate: as before
    assert len(set(seeds)) == 4 and all(0 <= s < 2**31 for s in seeds)
    assert [tuning.study_name(cfg, 'pi', r) for r in (0, 2)] == [
        'default/pi',
        'default/pi/replicate2',
    ]
    import optuna
    from optuna.distributions import FloatDistribution

    def first_trial(replicate: int) -> float:
        study = optuna.create_study(sampler=tuning.sampler_for_round(cfg, 0, replicate))
        return study.ask({'x': FloatDistribution(0.0, 1.0)}).params['x']

    assert len({first_trial(r) for r in range(4)}) == 4  # four different first rounds
    assert first_trial(0) == first_trial(0)


def test_a_null_removes_a_family_of_the_study_extended(tmp_path):
    robust = study_file.load_study(ROOT / 'config' / 'studies' / 'robust.yaml')
    assert list(robust.families) == [
        'pi', 'fuzzy_pi', 'fuzzy_pi_error_only', 'pi_ff', 'fuzzy_pi_ff', 'fuzzy_pi_error_only_ff'
    ]  # fmt: skip
    assert robust.replicates >= 4 and robust.trials == 64 and robust.budgets == (8, 16, 32, 64)
    pareto = study_file.load_study(ROOT / 'config' / 'studies' / 'robust_pareto.yaml')
    assert list(pareto.objectives) == ['tracking', 'smoothness']  # extends robust, its cost gone
    assert pareto.reference == {'tracking': 20.0, 'smoothness': 10.0}
    assert pareto.families == robust.families and pareto.test == robust.test


def test_the_robust_test_set_is_held_out_and_large_enough():
    cfg = study_file.load_study(ROOT / 'config' / 'studies' / 'robust.yaml')
    train = jobs.study_scenarios(cfg, cfg.train)
    test = jobs.study_scenarios(cfg, cfg.test)
    jobs.check_disjoint(train, test, str(cfg.path))
    assert len({s.name for s in train}) >= 6 and len({s.name for s in test}) >= 10
    masses = [s.sim.get('payload_mass', 0.0) for s in test]
    assert min(masses) >= 0.5 and max(masses) <= 8.0
    assert sum(1 for s in test if 'payload_pickup_time' in s.sim) >= 1
    assert sum(1 for s in test if 'push_force' in s.sim) >= 1


def test_a_test_set_that_shares_with_training_is_refused(tmp_path):
    def leak(doc):
        doc['test']['scenarios'].append('config/scenarios/lift_fast_3kg.yaml')

    cfg = study_file.load_study(_write(tmp_path, leak))
    train = jobs.study_scenarios(cfg, cfg.train)
    test = jobs.study_scenarios(cfg, cfg.test)
    with pytest.raises(study_file.StudyError, match='share a name'):
        jobs.check_disjoint(train, test, 'x')


# ------------------------------------------------------------------------ the quick study
# Each test below starts a process pool (or a Dask cluster): marked graph.
@pytest.fixture(scope='module', autouse=True)
def stop_resource_tracker():
    """A spawn process pool starts multiprocessing's resource tracker, which would outlive the
    module (conftest fails a module that leaves a process running): stop it at the end."""
    yield
    from multiprocessing import resource_tracker

    resource_tracker._resource_tracker._stop()


def _pool():
    return executors.make_executor(2)[0]


def _run(out: Path, executor, **kwargs) -> StudyResult:
    cfg = study_file.load_study(STUDY, quick=True, families=FAMILIES)
    return tuning.run_study(cfg, out, executor, log=lambda s: None, **kwargs)


def _trials(result: StudyResult) -> dict:
    return {
        f: [(r['number'], r['params'], r['values'], r['feasible']) for r in rows]
        for f, rows in result.trials.items()
    }


def _evaluations(result: StudyResult) -> list:
    skip = {'cpu_s'}
    return sorted(
        (
            tuple(sorted((k, v) for k, v in row.items() if k not in skip))
            for row in result.evaluations
        ),
        key=repr,
    )


@pytest.fixture(scope='module')
def pool_study(tmp_path_factory):
    out = tmp_path_factory.mktemp('pool')
    pool = _pool()
    try:
        return _run(out, pool)
    finally:
        pool.shutdown(wait=True)


@pytest.mark.graph
def test_quick_study_writes_everything(pool_study):
    result = pool_study
    out = result.out
    cfg = result.config
    for family in FAMILIES:
        assert len(result.trials[family]) == cfg.trials  # the same budget for each
    for name in ('report.md', 'trials.csv', 'runs.csv', 'evaluations.csv', 'summary.json',
                 'history.png', 'pareto.png', 'test_comparison.png', 'tuning_curves.png',
                 'pi.yaml', 'fuzzy_pi.yaml',
                 'fuzzy_pi_rules.yaml', 'optuna.journal'):  # fmt: skip
        assert (out / name).stat().st_size > 0, name
    units = len(cfg.test.files) * len(cfg.test.seeds)
    assert len(result.evaluations) == units * len(FAMILIES)
    assert len(result.train_runs) == cfg.trials * len(FAMILIES) * len(cfg.train.seeds)
    report = (out / 'report.md').read_text()
    assert 'Does the tuned Fuzzy-PI beat the equally tuned PI (no feed-forward)?' in report
    summary = yaml.safe_load((out / 'summary.json').read_text())
    d = summary['comparisons'][0]['metrics']['score']
    assert d['verdict'] == ps.verdict(d['lo'], d['hi'])
    assert ps.verdict_phrase('fuzzy_pi', 'pi', d['verdict']) in report
    # No engine in the study file: config/sim.yaml's, named in the summary and the report.
    sim = yaml.safe_load((ROOT / 'config' / 'sim.yaml').read_text())['/**']['ros__parameters']
    assert summary['engine'] == sim['engine']
    assert f'- Physics engine of every run: {sim["engine"]}.' in report


@pytest.mark.graph
def test_tuned_parameter_file_builds_the_controller_the_study_ran(pool_study):
    """The written file, read the way the node reads its --params-file list, gives the very
    parameters and rules document of the chosen trial's runs."""
    from fuzzypi_control.config import fuzzy_pi_parameters, read_documents
    from fuzzypi_experiments.params import node_parameters

    result = pool_study
    for family in FAMILIES:
        best = result.best[family]
        params, rules = trial_controller.controller(result.config.families[family], best['params'])
        files = [*trial_controller.FUZZY_PI_FILES, result.out / f'{family}.yaml']
        values = node_parameters('fuzzy_pi_node', files)
        expected = node_parameters('fuzzy_pi_node', trial_controller.FUZZY_PI_FILES, params)
        assert {k: v for k, v in values.items() if k != 'rules_path'} == {
            k: v for k, v in expected.items() if k != 'rules_path'
        }
        docs = read_documents(fuzzy_pi_parameters(values))
        if rules is None:
            assert values['rules_path'] == 'config/fuzzy_rules.yaml'
        else:
            assert yaml.safe_load(docs['rules_path']) == yaml.safe_load(rules)
            assert not Path(values['rules_path']).is_absolute()


@pytest.mark.graph
def test_dask_local_cluster_gives_the_same_numbers(pool_study, tmp_path):
    from distributed import Client, LocalCluster

    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host='127.0.0.1',
        dashboard_address=None,
    ) as cluster, Client(cluster) as client:  # fmt: skip
        for worker in cluster.scheduler.workers:
            assert worker.startswith('tcp://127.0.0.1:'), worker  # loopback only
        assert cluster.scheduler_address.startswith('tcp://127.0.0.1:')
        result = _run(tmp_path, client.get_executor())
    assert result.executed == pool_study.executed
    assert _trials(result) == _trials(pool_study)
    assert _evaluations(result) == _evaluations(pool_study)
    for name in ('fuzzy_pi_rules.yaml', 'pi.yaml', 'trials.csv'):
        assert (tmp_path / name).read_text() == (pool_study.out / name).read_text(), name

    def numbers(text: str) -> str:  # the report less its timing line
        return '\n'.join(line for line in text.splitlines() if 'runs computed' not in line)

    assert numbers((tmp_path / 'report.md').read_text()) == numbers(
        (pool_study.out / 'report.md').read_text()
    )


@pytest.mark.graph
def test_an_interrupted_study_resumes_without_repeating_a_finished_trial(pool_study, tmp_path):
    told: list = []

    def interrupt_after_three(family: str, trial: int) -> None:
        told.append((family, trial))
        if len(told) == 3:
            raise KeyboardInterrupt  # what Ctrl-C raises in the study process

    pool = _pool()
    with pytest.raises(executors.StudyInterruptedError):
        _run(tmp_path, pool, on_told=interrupt_after_three)
    pool.shutdown(wait=True)
    cached = jobs.RunCache(tmp_path / jobs.RUNS_FILE)
    assert len(cached.rows) >= 3  # the runs of the three trials told, at least

    import optuna

    storage = tuning.storage_for(tmp_path, None)
    first = {}
    for family in FAMILIES:
        s = optuna.load_study(study_name=f'default/{family}', storage=storage)
        first[family] = [
            (t.number, t.params, t.values) for t in s.get_trials() if t.state.name == 'COMPLETE'
        ]
    assert sum(len(v) for v in first.values()) == 3

    resumed_told: list = []
    pool = _pool()
    try:
        result = _run(tmp_path, pool, on_told=lambda f, t: resumed_told.append((f, t)))
    finally:
        pool.shutdown(wait=True)
    assert not set(resumed_told) & set(told)  # no finished trial told again
    assert result.executed + len(cached.rows) == pool_study.executed  # no run computed twice
    for family, kept in first.items():  # the finished trials kept as they were
        again = [(r['number'], r['params'], r['values']) for r in result.trials[family]]
        assert all(k in again for k in kept), (kept, again)
    assert _trials(result) == _trials(pool_study)  # as if never interrupted
    assert _evaluations(result) == _evaluations(pool_study)
    lines = (tmp_path / jobs.RUNS_FILE).read_text().splitlines()
    keys = [yaml.safe_load(line)['key'] for line in lines]
    assert len(keys) == len(set(keys))  # every run once in the cache


@pytest.mark.graph
def test_docs_writes_the_report_under_a_stamp_and_the_summary(pool_study, tmp_path, capsys):
    """``study --docs DIR`` (here a rerun of the finished quick study: nothing computed) writes
    DIR/study_default_quick.md, the report under one stamp line with its figures named, not
    linked, and DIR/study_default_quick.json, summary.json as it is."""
    out, docs = tmp_path / 'out', tmp_path / 'docs'
    shutil.copytree(pool_study.out, out)
    args = [str(STUDY), '--quick', '--workers', '1', '--out', str(out), '--docs', str(docs)]
    assert cli.main([*args, *(a for f in FAMILIES for a in ('--family', f))]) == 0
    assert '(0 runs computed)' in capsys.readouterr().out

    stamp, blank, report = (docs / 'study_default_quick.md').read_text().split('\n', 2)
    commit = git_commit(ROOT)  # its own test: tests/test_results_pages.py
    assert re.fullmatch(
        r'Generated by `make study` from config/studies/default\.yaml at commit '
        rf'{re.escape(commit)} on \d{{4}}-\d\d-\d\d \d\d:\d\d UTC, .+, {os.cpu_count()} cores',
        stamp,
    ), stamp
    assert blank == ''
    written = (out / 'report.md').read_text()
    images = [line for line in written.splitlines() if line.startswith('![')]
    assert len(images) == 4
    named = (
        'In `out/`, not copied here: `history.png`, `pareto.png`, `test_comparison.png`, '
        '`tuning_curves.png`.'
    )
    assert report == written.replace('\n'.join(images), named)

    summary = (out / 'summary.json').read_text()
    assert (docs / 'study_default_quick.json').read_text() == summary
    assert json.loads(summary)['runs_computed'] == 0  # the summary of this rerun
    assert 'at commit unknown on' in docs_page.stamp('a.yaml', tmp_path)  # not a git checkout
