"""One evaluation of all four scheduled gains (Kp_x, Ki_x, Kp_z, Ki_z) beside two fuzzy engines.

Same rule base (config/fuzzy_rules.yaml) in each, in one run:
* ours, fast path (``GainScheduler.gains``) and with diagnostics (``GainScheduler.evaluate``);
* pyfuzzylite 8 (constant outputs, weighted average: the same maths, checked to 1e-9 by the
  tests), in ``.venv-fuzzylite`` through ``scripts/make_fuzzylite_fixture.py --bench``, which
  times itself (the venv is created on demand);
* scikit-fuzzy 0.5 ``ControlSystemSimulation``: it has no singleton outputs, so each output set
  is a one-grid-step triangle and the result is a max-aggregated centroid, an approximation
  (its largest deviation from ours is reported in the note).
"""

from __future__ import annotations

import json
import random
import subprocess
import sys

import yaml

from benchmarks.common import ROOT, BenchResult, median_us

RULES = ROOT / 'config' / 'fuzzy_rules.yaml'
GOAL = '< 10 us and >= 500x faster than pyfuzzylite'


def _inputs(sched, n: int, seed: int = 1) -> list[tuple[float, float, float]]:
    rng = random.Random(seed)
    spans = [sched.x.s.universe, sched.z.s.universe, sched.x.s_dot.universe]
    return [tuple(rng.uniform(lo, hi) for lo, hi in spans) for _ in range(n)]


def _cycle(fn, points):
    it = iter(())

    def call():
        nonlocal it
        try:
            p = next(it)
        except StopIteration:
            it = iter(points)
            p = next(it)
        return fn(*p)

    return call


def _pyfuzzylite_us() -> tuple[float | None, str]:
    script = ROOT / 'scripts' / 'make_fuzzylite_fixture.py'
    try:
        done = subprocess.run(
            [sys.executable, str(script), '--bench', '--repeat', '1000'],
            capture_output=True,
            text=True,
            timeout=600,
            check=True,
        )
        res = json.loads(done.stdout.strip().splitlines()[-1])
        return float(res['median_us']), res['engine']
    except (subprocess.SubprocessError, OSError, ValueError, KeyError, IndexError) as exc:
        return None, f'pyfuzzylite unavailable: {exc}'


def _skfuzzy_system(cfg: dict, sched):
    import numpy as np
    import skfuzzy as fuzz
    from skfuzzy import control as ctrl

    names = cfg['set_names']

    def antecedent(label, var):
        peaks = var.peaks
        lo, hi = peaks[0], peaks[-1]
        ant = ctrl.Antecedent(np.linspace(lo, hi, 401), label)
        feet = [lo - 1.0, *peaks, hi + 1.0]
        for i, name in enumerate(names):
            ant[name] = fuzz.trimf(ant.universe, [feet[i], peaks[i], feet[i + 2]])
        return ant

    s_x, s_z = antecedent('s_x', sched.x.s), antecedent('s_z', sched.z.s)
    s_dot = antecedent('s_dot', sched.x.s_dot)
    cons = {}
    for out, vals in cfg['outputs'].items():
        lo, hi = min(vals) - 0.1, max(vals) + 0.1
        step = 0.001
        c = ctrl.Consequent(np.arange(lo, hi + step / 2, step), out, defuzzify_method='centroid')
        for name, v in zip(names, vals, strict=True):
            c[name] = fuzz.trimf(c.universe, [v - step, v, v + step])
        cons[out] = c
    rules = []
    for ell, row in enumerate(cfg['rules']):
        for j, out_set in enumerate(row):
            for axis, s in (('x', s_x), ('z', s_z)):
                rules.append(
                    ctrl.Rule(
                        s[names[j]] & s_dot[names[ell]],
                        (cons[f'kp_{axis}'][out_set], cons[f'ki_{axis}'][out_set]),
                    )
                )
    sim = ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules), cache=False)

    def evaluate(a: float, b: float, c: float):
        sim.input['s_x'], sim.input['s_z'], sim.input['s_dot'] = a, b, c
        sim.compute()
        return tuple(sim.output[o] for o in ('kp_x', 'ki_x', 'kp_z', 'ki_z'))

    return evaluate


def run() -> list[BenchResult]:
    from fuzzypi_control.fuzzy import scheduler_from_dict

    cfg = yaml.safe_load(RULES.read_text())
    sched = scheduler_from_dict(cfg)
    points = _inputs(sched, 1000)
    ours = median_us(_cycle(sched.gains, points), repeat=20000, warmup=500)
    ours_diag = median_us(_cycle(sched.evaluate, points), repeat=20000, warmup=500)
    fl_us, fl_name = _pyfuzzylite_us()
    results = [
        BenchResult(
            'fuzzy: 4 gains, one evaluation',
            ours,
            'us',
            fl_name,
            fl_us,
            GOAL,
            'GainScheduler.gains (X and Z engines, shared s_dot), scalar python',
        ),
        BenchResult(
            'fuzzy: 4 gains + memberships + 5x5 strengths',
            ours_diag,
            'us',
            fl_name,
            fl_us,
            GOAL,
            'GainScheduler.evaluate: what fuzzy_pi_node publishes',
        ),
    ]
    try:
        sk = _skfuzzy_system(cfg, sched)
    except ImportError as exc:
        results.append(
            BenchResult(
                'fuzzy: 4 gains vs scikit-fuzzy',
                ours,
                'us',
                'scikit-fuzzy',
                None,
                GOAL,
                f'scikit-fuzzy unavailable: {exc}',
            )
        )
        return results
    sk_us = median_us(_cycle(sk, points[:200]), repeat=200, warmup=5)
    dev = max(
        abs(a - b) for p in points[:200] for a, b in zip(sk(*p), sched.gains(*p), strict=True)
    )
    import skfuzzy

    results.append(
        BenchResult(
            'fuzzy: 4 gains vs scikit-fuzzy',
            ours,
            'us',
            f'scikit-fuzzy {skfuzzy.__version__} ControlSystemSimulation',
            sk_us,
            GOAL,
            f'skfuzzy approximates singletons (max-aggregated centroid): max |deviation| '
            f'{dev:.3g} over 200 inputs',
        )
    )
    return results


if __name__ == '__main__':
    for r in run():
        print(r.as_dict())
