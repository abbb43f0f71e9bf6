"""The fuzzy gain scheduler: fuzzification, Table 1, COA (eq. 12), agreement with pyfuzzylite."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
import yaml
from fuzzypi_control.fuzzy import (
    SET_NAMES,
    FuzzyConfigError,
    FuzzyEngine,
    FuzzyVariable,
    scheduler_from_dict,
)
from hypothesis import given
from hypothesis import strategies as st

ROOT = Path(__file__).resolve().parents[1]
FIXTURE = ROOT / 'tests' / 'data' / 'fuzzylite_gains.json'
RULES = ROOT / 'config' / 'fuzzy_rules.yaml'


def rules_cfg() -> dict:
    return yaml.safe_load(RULES.read_text())


def test_membership_is_a_partition_with_saturating_shoulders():
    v = FuzzyVariable.uniform('s', -1.0, 1.0)
    assert v.membership(-5.0) == (1.0, 0.0, 0.0, 0.0, 0.0)
    assert v.membership(-1.0) == (1.0, 0.0, 0.0, 0.0, 0.0)
    assert v.membership(5.0) == (0.0, 0.0, 0.0, 0.0, 1.0)
    assert v.membership(0.0) == (0.0, 0.0, 1.0, 0.0, 0.0)
    mu = v.membership(0.25)  # halfway between ZO (0) and PS (0.5)
    assert mu == pytest.approx((0.0, 0.0, 0.5, 0.5, 0.0))
    mu = v.membership(-0.6)  # 0.2 of the way from NL (-1) to NS (-0.5)... -> NL 0.2, NS 0.8
    assert mu == pytest.approx((0.2, 0.8, 0.0, 0.0, 0.0))


@given(st.floats(-10, 10, allow_nan=False))
def test_memberships_sum_to_one_and_at_most_two_fire(x):
    mu = FuzzyVariable('s', (-1.0, -0.2, 0.0, 0.1, 2.0)).membership(x)
    assert math.isclose(sum(mu), 1.0, abs_tol=1e-12)
    assert sum(1 for m in mu if m > 0) <= 2
    assert all(0.0 <= m <= 1.0 for m in mu)


def test_table1_orientation_rows_are_s_dot_columns_are_s():
    """At set peaks exactly one rule fires: the output is that cell's singleton."""
    cfg = rules_cfg()
    sched = scheduler_from_dict(cfg)
    sx = sched.x.s.peaks
    sd = sched.x.s_dot.peaks
    kp = dict(zip(SET_NAMES, cfg['outputs']['kp_x'], strict=True))
    for ell, row in enumerate(cfg['rules']):
        for j, out_set in enumerate(row):
            inf = sched.x.evaluate(sx[j], sd[ell])
            assert inf.outputs[0] == pytest.approx(kp[out_set])
            assert inf.rule_strength[j * 5 + ell] == pytest.approx(1.0)
            assert sum(inf.rule_strength) == pytest.approx(1.0)


def test_coa_by_hand_for_four_firing_rules():
    """Eq. (12) computed by hand on a 2x2 patch of a known matrix, both conjunctions."""
    names = SET_NAMES
    rules = [[names[(r + c) % 5] for c in range(5)] for r in range(5)]
    singletons = [0.0, 1.0, 2.0, 3.0, 4.0]
    var = FuzzyVariable.uniform('v', 0.0, 4.0)  # peaks 0..4
    s, s_dot = 1.25, 2.5  # s: NS 0.75, ZO 0.25 ; s_dot: ZO 0.5, PS 0.5
    for conj, tnorm in (('min', min), ('product', lambda a, b: a * b)):
        eng = FuzzyEngine(var, var, rules, {'y': singletons}, conj)
        num = den = 0.0
        for j, a in ((1, 0.75), (2, 0.25)):
            for ell, b in ((2, 0.5), (3, 0.5)):
                w = tnorm(a, b)
                num += w * singletons[(ell + j) % 5]
                den += w
        assert eng.outputs(s, s_dot)[0] == pytest.approx(num / den, abs=1e-15)
        inf = eng.evaluate(s, s_dot)
        assert inf.outputs == eng.outputs(s, s_dot)
        assert inf.rule_strength[1 * 5 + 2] == pytest.approx(tnorm(0.75, 0.5))
        assert sum(1 for w in inf.rule_strength if w > 0) == 4


@given(
    st.floats(-1.0, 1.0),
    st.floats(-1.0, 1.0),
    st.floats(-0.1, 0.1),
    st.sampled_from(['min', 'product']),
)
def test_gains_stay_inside_their_configured_ranges(s_x, s_z, s_dot, conj):
    cfg = {**rules_cfg(), 'conjunction': conj}
    sched = scheduler_from_dict(cfg)
    gains = sched.gains(s_x, s_z, s_dot)
    for name, g in zip(('kp_x', 'ki_x', 'kp_z', 'ki_z'), gains, strict=True):
        vals = cfg['outputs'][name]
        assert min(vals) - 1e-12 <= g <= max(vals) + 1e-12, name
    assert gains == sched.evaluate(s_x, s_z, s_dot)[:4]


def test_agrees_with_pyfuzzylite_fixture():
    """Same rule base in pyfuzzylite 8 (constant outputs, weighted average): within 1e-9."""
    fixture = json.loads(FIXTURE.read_text())
    inputs = fixture['inputs']
    assert len(inputs) >= 10_000
    for conj, expected in fixture['expected'].items():
        sched = scheduler_from_dict({**fixture['rule_base'], 'conjunction': conj})
        worst = 0.0
        for row, exp in zip(inputs, expected, strict=True):
            got = sched.gains(*row)
            worst = max(worst, *(abs(g - e) for g, e in zip(got, exp, strict=True)))
        assert worst <= 1e-9, f'{conj}: worst deviation {worst:.3g}'


def test_fixture_covers_saturated_edges():
    fixture = json.loads(FIXTURE.read_text())
    sched = scheduler_from_dict(fixture['rule_base'])
    lo, hi = sched.x.s.universe
    below = sum(1 for r in fixture['inputs'] if r[0] < lo)
    above = sum(1 for r in fixture['inputs'] if r[0] > hi)
    assert below > 100 and above > 100


def test_fixture_was_made_from_the_current_rule_base():
    """A stale fixture would still pass agreement; regenerate with the script if this fails."""
    fixture = json.loads(FIXTURE.read_text())
    assert fixture['rule_base'] == rules_cfg()


@pytest.mark.parametrize(
    ('mutate', 'match'),
    [
        (lambda c: c.update(rules=c['rules'][:4]), r'rules: rule matrix must have 5 rows'),
        (lambda c: c['rules'][2].pop(), r'rules\[2\]: .*5 entries'),
        (
            lambda c: c['rules'][1].__setitem__(3, 'HUGE'),
            r"rules\[1\]\[3\]: unknown set name 'HUGE'",
        ),
        (
            lambda c: c['inputs']['s']['universe'].update(x=[0.1, -0.1]),
            r'inputs.s.universe.x: .*empty or inverted',
        ),
        (
            lambda c: c['inputs']['s_dot'].update(universe=[0.0, 0.0]),
            r'inputs.s_dot.universe: .*empty or inverted',
        ),
        (lambda c: c['outputs'].pop('ki_z'), r'outputs.ki_z: missing'),
        (lambda c: c['outputs'].update(kp_x=[1, 2, 3]), r'outputs.kp_x: expected 5'),
        (lambda c: c.update(conjunction='max'), r"conjunction: 'max' is not one of"),
        (lambda c: c.pop('rules'), r'rules: missing'),
    ],
)
def test_malformed_rule_base_names_the_key(mutate, match):
    cfg = rules_cfg()
    mutate(cfg)
    with pytest.raises(FuzzyConfigError, match=match):
        scheduler_from_dict(cfg)
