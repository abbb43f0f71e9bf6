"""engine_parity's table: the goals judged from the figures, the page stamped like the others.

The measurement itself (both engines, every case) is ``engine_parity``'s run; here, its
judgement and its output on figures given by hand.
"""

from __future__ import annotations

from fuzzypi_experiments.engine_parity import CASES, Figure, as_json, markdown, page
from fuzzypi_experiments.results_pages import Stamp

STAMP = Stamp(commit='abc1234', utc='2026-12-22T02:00:00Z', cpu='a CPU', cores=2)


def test_goals_are_judged_on_the_difference_or_the_ratio():
    height = Figure('standing', 'torso height', 'mm', {'pybullet': 1091.2, 'mujoco': 1092.9},
                    'abs', 2.0)  # fmt: skip
    assert height.met is True and round(height.difference, 6) == 1.7
    assert Figure('s', 'h', 'mm', {'pybullet': 1.0, 'mujoco': 3.5}, 'abs', 2.0).met is False
    force = Figure('s', 'f', 'N', {'pybullet': 300.0, 'mujoco': 318.0}, 'rel', 0.05)
    assert force.met is False and abs(force.relative - 0.06) < 1e-12
    assert Figure('d', 'p', 'deg', {'pybullet': 0.3, 'mujoco': 0.5}).met is None  # no goal


def test_the_page_is_stamped_and_counts_the_goals_met():
    figures = [
        Figure('standing', 'torso height', 'mm', {'pybullet': 1091.2, 'mujoco': 1091.2}, 'abs', 2),
        Figure('standing', 'CoP x', 'mm', {'pybullet': 48.5, 'mujoco': 45.6}, 'abs', 2),
        Figure('sway', 'pitch', 'deg', {'pybullet': 0.0, 'mujoco': 0.44}),
    ]
    text = page(figures, STAMP)
    assert STAMP.line('engine_parity') in text
    assert 'Goals met: 1 of 2.' in text
    rows = markdown(figures)
    assert len(rows) == 2 + len(figures)
    assert rows[3].endswith('| within 2 mm | no |') and rows[4].endswith('|  |  |')
    assert as_json(figures)[2]['relative'] is None  # against a zero: no ratio


def test_every_case_names_each_figure_once_with_its_unit():
    names = [(case, name) for case, _, spec in CASES for name in spec]
    assert len(names) == len(set(names))
    assert {case for case, _ in names} >= {
        'standing, no payload', 'arm velocity step, then stop', 'push_reach_5kg (Fuzzy-PI)',
        'pickup_5kg (PI)',
    }  # fmt: skip
    assert all(unit for _, _, spec in CASES for unit, _, _ in spec.values())


def test_a_pipe_in_a_name_does_not_split_its_cell():
    (row,) = markdown([Figure('case', 'peak |x|', 'mm', {'pybullet': 1.0, 'mujoco': 2.0})])[2:]
    assert row.count(' | ') == 8 and 'peak \\|x\\|' in row


def test_the_report_shows_the_parity_table_and_where_it_came_from(tmp_path):
    """The report's parity section: from make parity's JSON page (analyze --parity FILE,
    read_parity), its figures as the page shows them with the page's stamp; measured by the
    analysis (--parity measure, make demo's), said so; how to make it where there is none; a page
    of another kind refused, naming the file."""
    import json
    from dataclasses import asdict

    import pytest
    from fuzzypi_experiments.analysis import read_parity
    from fuzzypi_experiments.report import parity
    from fuzzypi_experiments.runs import AnalysisError

    figures = [
        Figure('standing', 'torso height', 'mm', {'pybullet': 1091.2, 'mujoco': 1091.9}, 'abs', 2),
        Figure('standing', 'foot force', 'N', {'pybullet': 300.0, 'mujoco': 330.0}, 'rel', 0.05),
        Figure('sway', 'pitch', 'deg', {'pybullet': 0.3, 'mujoco': 0.44}),
    ]
    path = tmp_path / 'engine_parity.json'
    path.write_text(json.dumps({'figures': as_json(figures), 'stamp': asdict(STAMP)}))
    section = parity.markdown(read_parity(path))
    assert STAMP.line('make parity') + ', not by this run' in section
    assert 'Goals met: 1 of 2.' in section
    assert section.endswith('\n'.join(markdown(figures)))  # the page's own table, row for row
    measured = parity.markdown({'source': 'measure', 'figures': as_json(figures)})
    assert 'Measured by this analysis' in measured and 'not by this run' not in measured
    assert measured.endswith('\n'.join(markdown(figures)))
    assert read_parity(tmp_path / 'none.json') is None
    assert 'No engine parity table yet: `make parity`' in parity.markdown(None)
    path.write_text(json.dumps({'rows': []}))
    with pytest.raises(AnalysisError, match=r'engine_parity\.json: not an engine_parity page'):
        read_parity(path)
