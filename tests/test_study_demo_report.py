"""The demo's report beside the fair baseline: the tuned PI and Fuzzy-PI (experiment.yaml
``tuned:``) against the paper's, the counts and the conclusion computed from known numbers."""

from __future__ import annotations

import pytest
import yaml
from fuzzypi_experiments.experiment import COMPENSATED, experiment_cases, tuned_cases
from fuzzypi_experiments.report import compensation, fair_baseline
from fuzzypi_experiments.report.common import BATCH_NOTE
from fuzzypi_experiments.results_pages import Stamp, experiment_markdown
from graph import ROOT

STAMP = Stamp('abc1234', '2026-01-01T00:00:00Z', 'a CPU', 2)


def _ours(pi: float, fuzzy: float) -> dict:
    return {'pi': dict.fromkeys('xyz', pi), 'fuzzy_pi': dict.fromkeys('xyz', fuzzy)}


def _tuned(tuned_pi: float, tuned_fuzzy: float) -> dict:
    cell = {'tuned_pi': dict.fromkeys('xyz', tuned_pi)}
    cell['tuned_fuzzy_pi'] = dict.fromkeys('xyz', tuned_fuzzy)
    files = {'tuned_pi': 'config/tuned/pi.yaml', 'tuned_fuzzy_pi': 'config/tuned/fuzzy_pi.yaml'}
    return {'files': files, 'ours': {'mass': cell}}


@pytest.mark.parametrize(
    ('tuned_pi', 'tuned_fuzzy', 'needle', 'beats'),
    [
        (0.02, 0.01, 'conclusion stands', 3),  # tuned Fuzzy-PI better everywhere
        (0.01, 0.02, 'conclusion is reversed', 3),  # tuned PI better everywhere
        (0.05, 0.04, 'conclusion stands', 0),  # the tuned PI does not beat the paper's Fuzzy-PI
    ],
)
def test_the_conclusion_follows_the_numbers(tuned_pi, tuned_fuzzy, needle, beats):
    ours = {'mass': _ours(0.04, 0.03)}
    counts = fair_baseline.fair_baseline(ours, _tuned(tuned_pi, tuned_fuzzy), ['mass']).counts
    assert counts is not None and counts.n_cells == 3
    assert counts.paper_better == 3
    assert counts.tuned_pi_beats_paper_fuzzy == beats
    assert needle in counts.conclusion
    assert ('tuning' in counts.conclusion) == (beats > 0)


def test_a_partial_win_names_the_axes():
    ours = {'mass': _ours(0.04, 0.03)}
    tuned = _tuned(0.02, 0.01)
    tuned['ours']['mass']['tuned_fuzzy_pi']['y'] = 0.03  # worse than the tuned PI's 0.02 on Y
    counts = fair_baseline.fair_baseline(ours, tuned, ['mass']).counts
    assert counts is not None and counts.tuned_better == 2
    assert 'holds only in part' in counts.conclusion
    assert 'not on mass Y' in counts.conclusion


def test_without_both_tuned_controllers_there_are_rows_but_no_counts():
    ours = {'mass': _ours(0.04, 0.03)}
    tuned = _tuned(0.02, 0.01)
    del tuned['ours']['mass']['tuned_fuzzy_pi']
    baseline = fair_baseline.fair_baseline(ours, tuned, ['mass'])
    assert baseline.counts is None and len(baseline.rows) == 3
    text = fair_baseline.markdown(baseline, 6)
    assert '| mass, Z | 0.04000 | 0.03000 | 0.02000 |' in text
    assert 'condition-axes' not in text


def test_the_section_renders_and_says_so_when_there_are_no_tuned_runs():
    ours = {'mass': _ours(0.04, 0.03)}
    text = fair_baseline.markdown(
        fair_baseline.fair_baseline(ours, _tuned(0.02, 0.01), ['mass']), 6
    )
    assert text.startswith('## The fair baseline')
    assert '| mass, Z | 0.04000 | 0.03000 | 0.02000 | 0.01000 |' in text
    assert '`config/tuned/pi.yaml`' in text
    assert 'Mean abs(desired - measured) from 6 s [m]:' in text
    assert "- Of the 3 condition-axes, the paper's Fuzzy-PI beats the paper's PI on 3" in text
    empty = fair_baseline.markdown(fair_baseline.fair_baseline(ours, {}, ['mass']), 6)
    assert 'No run of a tuned controller was recorded' in empty
    assert '| condition, axis |' not in empty


def test_the_tuned_runs_of_the_experiment_file_use_committed_parameter_files():
    """Each tuned controller of config/experiment.yaml runs in every condition from a parameter
    file in the checkout, and the paper's cases are unchanged by it."""
    experiment = yaml.safe_load((ROOT / 'config' / 'experiment.yaml').read_text())
    cases = tuned_cases(experiment)
    assert {c.controller for c in cases} == {'tuned_pi', 'tuned_fuzzy_pi'}
    assert len(cases) == 2 * len(experiment['conditions'])
    for case in cases:
        (file,) = case.params_files
        assert (ROOT / file).is_file() and not file.startswith('/'), file
        params = yaml.safe_load((ROOT / file).read_text())['fuzzy_pi_node']['ros__parameters']
        rules = params.get('rules_path')
        assert rules is None or (ROOT / rules).is_file(), rules
    paper = [c.name for c in experiment_cases()[0]]
    assert not {c.name for c in cases} & set(paper)


def test_the_compensated_runs_have_their_own_section_marked_beyond_the_paper():
    ours = {'mass': _ours(0.04, 0.03)}
    comp = {
        'ours': {'mass': {'tuned_pi_ff_comp': dict.fromkeys('xyz', 0.005)}},
        'files': {'tuned_pi_ff_comp': 'config/tuned/pi_ff_comp.yaml'},
    }
    values = compensation.compensated(ours, _tuned(0.02, 0.01), comp, ['mass'])
    text = compensation.markdown(values, 6, [0.47])
    assert text.startswith("## Beyond the paper: the torso's motion cancelled")
    assert (
        '| PI (paper) | Fuzzy-PI (paper) | tuned_pi | tuned_fuzzy_pi | tuned_pi_ff_comp '
        '(beyond the paper) |' in text
    )
    assert '| mass, Z | 0.04000 | 0.03000 | 0.02000 | 0.01000 | 0.00500 |' in text
    assert '`config/tuned/pi_ff_comp.yaml`' in text
    assert 'it leans by 0.47 deg at most' in text
    empty = compensation.markdown(compensation.compensated(ours, {}, {}, ['mass']), 6, [])
    assert 'No run with the torso compensation was recorded' in empty


def test_the_compensated_runs_of_the_experiment_file_turn_the_compensation_on():
    experiment = yaml.safe_load((ROOT / 'config' / 'experiment.yaml').read_text())
    cases = tuned_cases(experiment, COMPENSATED)
    assert {c.controller for c in cases} == {'tuned_pi_ff_comp', 'tuned_fuzzy_pi_ff_comp'}
    for case in cases:
        (file,) = case.params_files
        doc = yaml.safe_load((ROOT / file).read_text())
        assert doc['ik_node']['ros__parameters'] == {'torso_compensation': True}
        assert doc['fuzzy_pi_node']['ros__parameters']['feedforward'] is True
    paper = [c.name for c in experiment_cases()[0]]
    assert not {c.name for c in cases} & set(paper)


def test_sections_from_the_in_process_batch_say_so_in_one_sentence():
    """table2.json's ``source: batch`` (analyze --tuned-runs batch, the demo's default) puts the
    sentence under both tables; runs read from bags have none."""
    ours = {'mass': _ours(0.04, 0.03)}
    comp = {
        'ours': {'mass': {'tuned_pi_ff_comp': dict.fromkeys('xyz', 0.005)}},
        'files': {'tuned_pi_ff_comp': 'config/tuned/pi_ff_comp.yaml'},
    }
    for source, said in (('batch', 1), ('bags', 0)):
        tuned, compensated = {**_tuned(0.02, 0.01), 'source': source}, {**comp, 'source': source}
        fair = fair_baseline.markdown(fair_baseline.fair_baseline(ours, tuned, ['mass']), 6)
        values = compensation.compensated(ours, tuned, compensated, ['mass'])
        comp_text = compensation.markdown(values, 6, [0.47])
        assert fair.count(BATCH_NOTE) == said and comp_text.count(BATCH_NOTE) == said, source
        assert 'in-process batch' not in fair.replace(BATCH_NOTE, ''), source
        table = {'metric': 'm', 'ours': ours, 'paper': {}, 'tuned': tuned}
        page = experiment_markdown(table, STAMP)
        assert page.count('have no bags') == said, source
    # no tuned run at all: nothing to say where it came from
    empty = {'metric': 'm', 'ours': ours, 'tuned': {'files': {}, 'ours': {}, 'source': 'batch'}}
    assert 'have no bags' not in experiment_markdown(empty, STAMP)
