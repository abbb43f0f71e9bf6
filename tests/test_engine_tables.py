"""Table 2 and the fair baseline on the engines the bags were not recorded on (engine_tables), the
report's section on them, and ``analyze --engines``: the option's refusals, the section against
numbers the test chose, the batch's numbers against a plain mean of its runs, the tuned files'
gains in the tuned runs, and the report otherwise as it was."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml
from fuzzypi_bag.msgdefs import installed_typestore
from fuzzypi_experiments.batch import simulate_case
from fuzzypi_experiments.engine_tables import engine_table, parse_engines
from fuzzypi_experiments.experiment import TUNED, experiment_cases, tuned_cases
from fuzzypi_experiments.report import engines as section
from fuzzypi_experiments.runs import AnalysisError
from graph import ROOT
from test_analysis_oracle import CONDITIONS, CONTROLLERS, TYPES, write_run

HEADING = '## Table 2 and the fair baseline on PyBullet and MuJoCo'


# ------------------------------------------------------------------------------ --engines
def test_engines_name_the_bags_engine_and_the_others_in_the_order_given():
    sim = yaml.safe_load((ROOT / 'config' / 'sim.yaml').read_text())
    default = sim['/**']['ros__parameters']['engine']
    others = tuple(e for e in ('pybullet', 'mujoco') if e != default)
    assert parse_engines('pybullet,mujoco') == (default, others)
    assert parse_engines('mujoco, pybullet', 'mujoco') == ('mujoco', ('pybullet',))
    assert parse_engines('pybullet', 'pybullet') == ('pybullet', ())


@pytest.mark.parametrize(
    ('text', 'bags', 'cause'),
    [
        ('pybullet,bullet', None, 'expected distinct engines'),
        ('pybullet,pybullet', None, 'expected distinct engines'),
        (',', None, 'expected distinct engines'),
        ('mujoco', 'pybullet', "leaves out pybullet, the bags' engine"),
        ('mujoco', 'webots', '--bags-engine: expected one of'),
    ],
)
def test_engines_that_cannot_be_read_are_refused_naming_the_cause(text, bags, cause):
    with pytest.raises(AnalysisError, match=cause):
        parse_engines(text, bags)


# ------------------------------------------------------------------------ report section
def _dev(x: float, y: float, z: float) -> dict[str, float]:
    return {'x': x, 'y': y, 'z': z}


def _table() -> dict:
    """In mm, chosen so that the engines agree on the paper's pair and the tuned pair, and
    disagree on one cell of the tuned PI against the paper's Fuzzy-PI (mass Y)."""
    ablation = _dev(5, 5, 5)
    ours = {
        'no_mass': {
            'pi': _dev(4, 2, 30),
            'fuzzy_pi': _dev(3, 3, 20),
            'fuzzy_pi_error_only': ablation,
        },
        'mass': {'pi': _dev(4, 2, 30), 'fuzzy_pi': _dev(5, 1, 20), 'fuzzy_pi_error_only': ablation},
    }
    tuned = {
        'no_mass': {'tuned_pi': _dev(1, 2, 16), 'tuned_fuzzy_pi': _dev(2, 2, 9)},
        'mass': {'tuned_pi': _dev(1, 0.5, 16), 'tuned_fuzzy_pi': _dev(2, 3, 9)},
    }
    other = json.loads(json.dumps({'ours': ours, 'tuned': tuned}))
    other['tuned']['mass']['tuned_pi']['y'] = 1.5  # MuJoCo: not below the paper's Fuzzy-PI (1)
    other['ours']['no_mass']['pi']['z'] = 31.0  # a number only MuJoCo's column has
    files = {'tuned_pi': 'config/tuned/pi.yaml', 'tuned_fuzzy_pi': 'config/tuned/fuzzy_pi.yaml'}
    return {
        'ours': _metres(ours),
        'tuned': {'files': files, 'ours': _metres(tuned)},
        'engine': 'pybullet',
        'other_engines': {
            'mujoco': {
                'source': 'batch',
                'ours': _metres(other['ours']),
                'tuned': {'files': files, 'ours': _metres(other['tuned'])},
            }
        },
    }


def _metres(mm: dict) -> dict:
    return {
        c: {k: {a: v / 1000 for a, v in d.items()} for k, d in by.items()} for c, by in mm.items()
    }


def _section(table: dict) -> str:
    return section.markdown(
        section.results(table),
        ['no_mass', 'mass'],
        ['pi', 'fuzzy_pi', 'fuzzy_pi_error_only'],
        ['tuned_pi', 'tuned_fuzzy_pi'],
        6.0,
    )


def test_the_section_sets_each_run_on_each_engine_side_by_side():
    text = _section(_table()).splitlines()
    assert text[0] == HEADING
    header = ' | '.join(f'{a} {e}' for a in 'XYZ' for e in ('PyBullet', 'MuJoCo'))
    assert f'| condition | controller | {header} |' in text
    rows = [line for line in text if line.startswith('| no_mass') or line.startswith('| mass')]
    assert rows[0] == '| no_mass | pi | 0.00400 | 0.00400 | 0.00200 | 0.00200 | 0.03000 | 0.03100 |'
    assert rows[-1] == (
        '| mass | tuned_fuzzy_pi | 0.00200 | 0.00200 | 0.00300 | 0.00300 | 0.00900 | 0.00900 |'
    )
    assert [r.split(' | ')[1] for r in rows] == [
        'pi', 'fuzzy_pi', 'fuzzy_pi_error_only', 'tuned_pi', 'tuned_fuzzy_pi',
    ] * 2  # fmt: skip


def test_the_section_says_where_the_engines_agree_on_who_beats_whom():
    text = _section(_table())
    # The paper's Fuzzy-PI below the paper's PI: no_mass X, no_mass Z, mass Y, mass Z on both.
    assert (
        "- Of the 6 condition-axes, the paper's Fuzzy-PI beats the paper's PI on: PyBullet 4, "
        'MuJoCo 4. The engines agree: yes (the same condition-axes).'
    ) in text
    # The tuned Fuzzy-PI below the tuned PI: no_mass Z and mass Z on both.
    assert (
        'the tuned Fuzzy-PI beats the tuned PI on: PyBullet 2, MuJoCo 2. The engines agree: yes'
    ) in text
    # The tuned PI below the paper's Fuzzy-PI: everywhere but mass Y on MuJoCo (1.5 > 1).
    assert (
        "the tuned PI beats the paper's Fuzzy-PI on: PyBullet 6, MuJoCo 5. The engines agree: no "
        '(PyBullet: no_mass X, no_mass Y, no_mass Z, mass X, mass Y, mass Z; MuJoCo: no_mass X, '
        'no_mass Y, no_mass Z, mass X, mass Z).'
    ) in text
    assert text.count('- PyBullet: ') == 1 and text.count('- MuJoCo: ') == 1


def test_without_other_engines_there_is_no_section():
    table = {k: v for k, v in _table().items() if k not in ('engine', 'other_engines')}
    assert section.results(table) == ()
    assert _section(table) == ''


# ------------------------------------------------------------------------- batch numbers
DURATION, METRIC_START = 1.2, 0.6  # s: 300 control steps, the metric over their second half


def _plain_deviation(series, start: float) -> dict[str, float]:
    """Table 2's metric by a plain loop over the samples (not paper_metrics)."""
    sums, n = [0.0, 0.0, 0.0], 0
    for t, want, got in zip(series.t, series.desired, series.measured, strict=True):
        if t >= start - 1e-9:
            for k in range(3):
                sums[k] += abs(float(want[k]) - float(got[k]))
            n += 1
    return {a: s / n for a, s in zip('xyz', sums, strict=True)}


@pytest.mark.graph
@pytest.mark.slow
def test_the_engine_table_is_the_batch_on_that_engine_with_the_tuned_files_gains():
    cases, experiment = experiment_cases()
    paper = [c for c in cases if c.name == 'mass_pi']
    tuned = [c for c in tuned_cases(experiment, TUNED) if c.name == 'mass_tuned_pi']
    files = dict(experiment[TUNED])
    got = engine_table(paper, tuned, files, DURATION, METRIC_START, 'mujoco')
    assert got['source'] == 'batch' and got['tuned']['files'] == files
    for case, where in ((paper[0], got['ours']), (tuned[0], got['tuned']['ours'])):
        run = simulate_case(case, DURATION, engine='mujoco').series
        want = _plain_deviation(run, METRIC_START)
        assert where == {'mass': {case.controller: pytest.approx(want, rel=1e-12, abs=0.0)}}
    # The tuned run ran with its file's gains (a PI: they never change), read here by yaml.
    doc = yaml.safe_load((ROOT / files['tuned_pi']).read_text())['fuzzy_pi_node']['ros__parameters']
    run = simulate_case(tuned[0], DURATION, engine='mujoco').series
    assert np.array_equal(run.kp[:, [0, 2]], np.tile(np.array(doc['kp'])[[0, 2]], (len(run.t), 1)))
    assert got['tuned']['ours'] != {'mass': {'tuned_pi': got['ours']['mass']['pi']}}
    # Deterministic: the same numbers again.
    assert engine_table(paper, tuned, files, DURATION, METRIC_START, 'mujoco') == got


# --------------------------------------------------------------------- through analyze
@pytest.mark.graph
@pytest.mark.slow
def test_analyze_adds_the_other_engine_and_leaves_the_rest_of_the_report_as_it_was(tmp_path):
    """Synthetic bags (test_analysis_oracle's), analysed with the default engines and with the
    bags' engine alone: the same report but for the new section, the same table2.json but for
    the new keys, and MuJoCo's numbers those of its batch runs."""
    from fuzzypi_experiments.analysis import main as analyze  # the console script, in process

    ts = installed_typestore(list(TYPES.values()))
    experiment = yaml.safe_load((ROOT / 'config' / 'experiment.yaml').read_text())
    experiment.update(
        duration=DURATION, metric_start=METRIC_START, conditions=CONDITIONS, controllers=CONTROLLERS
    )
    (tmp_path / 'experiment.yaml').write_text(yaml.safe_dump(experiment))
    for run, (condition, controller) in enumerate((c, k) for c in CONDITIONS for k in CONTROLLERS):
        write_run(tmp_path / 'bags' / f'{condition}_{controller}', ts, run, controller)
    common = ['--bags', str(tmp_path / 'bags'), '--experiment', str(tmp_path / 'experiment.yaml')]
    common += ['--tuned-runs', 'bags', '--estimated-runs', 'bags']  # synthetic: the paper's alone
    assert analyze([*common, '--out', str(tmp_path / 'both'), '--bags-engine', 'pybullet']) == 0
    assert analyze([*common, '--out', str(tmp_path / 'one'), '--engines', 'pybullet']) == 0
    both = json.loads((tmp_path / 'both' / 'table2.json').read_text())
    one = json.loads((tmp_path / 'one' / 'table2.json').read_text())
    assert {k: v for k, v in both.items() if k not in ('engine', 'other_engines')} == one
    assert both['engine'] == 'pybullet' and list(both['other_engines']) == ['mujoco']
    mujoco = both['other_engines']['mujoco']
    assert mujoco['tuned']['ours'] == {}  # no tuned bags: no tuned runs on MuJoCo either
    cases, _ = experiment_cases(str(tmp_path / 'experiment.yaml'))
    for case in cases:
        run = simulate_case(case, DURATION, engine='mujoco').series
        want = _plain_deviation(run, METRIC_START)
        got = mujoco['ours'][case.condition][case.controller]
        assert got == pytest.approx(want, rel=1e-12, abs=0.0), case.name
    report = (tmp_path / 'both' / 'report.md').read_text()
    start = report.index(HEADING)
    end = report.index('\n## ', start + 1)
    assert report[:start] + report[end + 1 :] == (tmp_path / 'one' / 'report.md').read_text()
    assert '| no_mass | pi | ' in report[start:end]


@pytest.mark.graph  # worker processes
@pytest.mark.slow
def test_a_case_pool_runs_the_cases_of_this_process_in_order_to_the_bit(tmp_path, monkeypatch):
    """batch.simulate_cases in two worker processes (a CasePool, used twice: the workers keep
    their settled stances) gives the runs of this process, in the order of the cases, and the
    workers' settle folders are gone once the pool is closed."""
    import tempfile

    from fuzzypi_experiments.batch import CasePool, simulate_cases

    monkeypatch.setattr(tempfile, 'tempdir', str(tmp_path))  # the workers' too: they fork
    cases = [c for c in experiment_cases()[0] if c.name in ('mass_pi', 'no_mass_fuzzy_pi')]
    cases += cases[::-1]  # more runs than workers, each stance twice
    here = list(simulate_cases(cases, 0.4, engine='mujoco'))
    with CasePool(2) as pool:
        for _ in range(2):
            there = list(simulate_cases(cases, 0.4, engine='mujoco', pool=pool))
            assert [r.series.name for r in there] == [c.name for c in cases]
            for a, b in zip(here, there, strict=True):
                for field in ('t', 'desired', 'measured', 'command', 'kp', 'ki', 'momentum'):
                    assert np.array_equal(getattr(a.series, field), getattr(b.series, field))
                assert np.array_equal(a.plant.positions, b.plant.positions)
        pybullet = list(simulate_cases(cases, 0.2, pool=pool))  # an engine that saves files
        assert [r.series.name for r in pybullet] == [c.name for c in cases]
        assert list(tmp_path.glob('fuzzypi_settled_*'))  # the workers' stances, kept
    assert not list(tmp_path.glob('fuzzypi_settled_*'))
