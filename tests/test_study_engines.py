"""One study on two physics engines: the study file's ``engine`` (config/studies/mujoco.yaml is the
default study but for it), what its runs get, and ``study --compare-engines``: each verdict on
each engine and whether they agree, against summaries whose answers the test chose."""

from __future__ import annotations

import copy
import json
import re
from dataclasses import fields
from pathlib import Path

import pytest
import yaml
from fuzzypi_studies import cli, engine_verdicts, jobs, study_file

ROOT = Path(__file__).resolve().parents[1]
DEFAULT = ROOT / 'config' / 'studies' / 'default.yaml'
MUJOCO = ROOT / 'config' / 'studies' / 'mujoco.yaml'


# ------------------------------------------------------------------------ the study file
def test_the_mujoco_study_is_the_default_study_but_for_its_engine_and_name():
    default, mujoco = study_file.load_study(DEFAULT), study_file.load_study(MUJOCO)
    assert (default.engine, mujoco.engine) == (None, 'mujoco')
    differ = {
        f.name for f in fields(default) if getattr(default, f.name) != getattr(mujoco, f.name)
    }
    assert differ == {'name', 'path', 'description', 'engine'}
    assert mujoco.name == 'mujoco'  # its results: results/study/mujoco/


def test_every_run_of_the_mujoco_study_is_on_mujoco_and_none_shares_a_key_with_the_default():
    default, mujoco = study_file.load_study(DEFAULT), study_file.load_study(MUJOCO)
    for which in ('train', 'test'):
        ours = jobs.study_scenarios(mujoco, getattr(mujoco, which))
        theirs = jobs.study_scenarios(default, getattr(default, which))
        assert [s.sim['engine'] for s in ours] == ['mujoco'] * len(ours)
        # The default study's runs as they were (its cached runs keep their keys) ...
        assert all('engine' not in s.sim for s in theirs)
        # ... and otherwise the same runs.
        assert [{k: v for k, v in s.sim.items() if k != 'engine'} for s in ours] == [
            s.sim for s in theirs
        ]
        keys = {jobs.Job('pi', None, s).key for s in ours}
        assert not keys & {jobs.Job('pi', None, s).key for s in theirs}
    sim = yaml.safe_load((ROOT / 'config' / 'sim.yaml').read_text())
    assert jobs.study_engine(default) == sim['/**']['ros__parameters']['engine']
    assert jobs.study_engine(mujoco) == 'mujoco'


def test_an_unknown_engine_is_refused_naming_the_key(tmp_path):
    path = tmp_path / 'study.yaml'
    path.write_text(f'extends: {MUJOCO}\nengine: webots\n')
    with pytest.raises(study_file.StudyError, match=r"engine: expected one of \['pybullet', "):
        study_file.load_study(path)


def test_a_scenario_that_names_another_engine_is_refused(tmp_path):
    scenario = yaml.safe_load((ROOT / 'config/scenarios/reach_fast_5kg.yaml').read_text())
    scenario['engine'] = 'pybullet'
    (tmp_path / 'reach.yaml').write_text(yaml.safe_dump(scenario))
    path = tmp_path / 'study.yaml'
    path.write_text(
        f'extends: {MUJOCO}\ntest: {{scenarios: [{tmp_path / "reach.yaml"}], seeds: [11]}}\n'
    )
    cfg = study_file.load_study(path)
    with pytest.raises(study_file.StudyError, match='names engine: pybullet'):
        jobs.study_scenarios(cfg, cfg.test)


# --------------------------------------------------------------------- --compare-engines
def _difference(mean: float, lo: float, hi: float, verdict: str) -> dict:
    return {'mean': mean, 'lo': lo, 'hi': hi, 'verdict': verdict, 'groups_better': 0, 'groups': 3}


def _summary(engine: str, verdicts: list[tuple[str, str]]) -> dict:
    """A summary with one comparison per (test-set verdict, across-scenarios verdict)."""
    comparisons = [
        {
            'a': f'a{i}',
            'b': f'b{i}',
            'question': f'Question {i}?',
            'metrics': {'score': _difference(-0.5 + i, -0.75 + i, -0.25 + i, test)},
            'across_scenarios': {'score': _difference(-0.5 + i, -2.0, 1.0 + i, across)},
        }
        for i, (test, across) in enumerate(verdicts)
    ]
    same = {k: f'same {k}' for k in engine_verdicts.SAME}
    return {
        **same, 'units': 15, 'name': engine, 'study_file': f'config/studies/{engine}.yaml',
        'engine': engine, 'comparisons': comparisons,
    }  # fmt: skip


def _write(tmp_path: Path, name: str, summary: dict) -> Path:
    folder = tmp_path / name
    folder.mkdir()
    (folder / 'summary.json').write_text(json.dumps(summary))
    return folder


@pytest.mark.graph  # runs git, for the stamp
def test_the_table_holds_each_verdict_on_each_engine_and_whether_they_agree(tmp_path, capsys):
    a = _summary('pybullet', [('worse', 'no difference'), ('better', 'better')])
    b = _summary('mujoco', [('worse', 'worse'), ('no difference', 'better')])
    b['comparisons'][1]['metrics']['score'] = _difference(-0.2, -0.4, 0.1, 'no difference')
    out = tmp_path / 'engines.md'
    paths = [_write(tmp_path, 'default', a), _write(tmp_path, 'mujoco', b) / 'summary.json']
    assert cli.main(['--compare-engines', *map(str, paths), '--out', str(out)]) == 0
    text = out.read_text()
    assert capsys.readouterr().out == text
    assert re.match(
        r'Generated by `study --compare-engines` at commit \S+ on .+ UTC, .+, \d+ cores\n\n# ', text
    )
    rows = [line for line in text.splitlines() if line.startswith('| Question')]
    assert rows == [
        '| Question 0? | a0 | b0 | worse (-0.500 [-0.750, -0.250]) | worse (-0.500 [-0.750, '
        '-0.250]) | yes | no difference (-0.500 [-2.000, +1.000]) | worse (-0.500 [-2.000, '
        '+1.000]) | no |',
        '| Question 1? | a1 | b1 | better (+0.500 [+0.250, +0.750]) | no difference (-0.200 '
        '[-0.400, +0.100]) | no | better (+0.500 [-2.000, +2.000]) | better (+0.500 [-2.000, '
        '+2.000]) | yes |',
    ]
    assert '| question | a | b | test set: PyBullet | MuJoCo | agree |' in text
    assert 'The engines agree on 1 of 2 verdicts on the test set and on 1 of 2 across' in text


def test_a_comparison_without_a_finite_objective_is_not_answered_on_that_engine():
    a = _summary('pybullet', [('worse', 'worse')])
    b = copy.deepcopy(a) | {'engine': 'mujoco'}
    b['comparisons'][0]['metrics'] = {}
    (row,) = engine_verdicts.rows([a, b], ['a', 'b'])
    assert [v.cell() for v in row.test][1] == 'not answered' and not row.agree
    assert row.agree_across


@pytest.mark.parametrize(
    ('change', 'cause'),
    [
        (lambda s: s.update(seed='another seed'), "seed differs from a's"),
        (lambda s: s.update(test='other scenarios'), 'test differs'),
        (lambda s: s['comparisons'].reverse(), "its comparisons are not a's"),
        (lambda s: s.update(engine='pybullet'), 'one engine twice'),
    ],
)
def test_two_summaries_that_are_not_one_study_on_two_engines_are_refused(change, cause):
    a = _summary('pybullet', [('worse', 'worse'), ('better', 'better')])
    b = copy.deepcopy(a) | {'engine': 'mujoco'}
    change(b)
    with pytest.raises(study_file.StudyError, match=cause):
        engine_verdicts.markdown([a, b], ['a', 'b'])


def test_a_summary_without_an_engine_is_its_study_files(tmp_path, capsys):
    """A summary written before summary.json named the engine: the study file says it."""
    summary = _summary('x', [('worse', 'worse')])
    del summary['engine']
    summary['study_file'] = 'config/studies/default.yaml'
    sim = yaml.safe_load((ROOT / 'config' / 'sim.yaml').read_text())
    assert engine_verdicts.engine_of(summary) == sim['/**']['ros__parameters']['engine']
    assert engine_verdicts.engine_of({**summary, 'study_file': str(MUJOCO)}) == 'mujoco'
    assert cli.main(['--compare-engines', str(tmp_path / 'none'), str(tmp_path)]) == 2
    assert 'cannot read a study summary' in capsys.readouterr().err
