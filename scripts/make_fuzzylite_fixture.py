#!/usr/bin/env python3
"""Run the Fuzzy-PI rule base through pyfuzzylite, the reference engine.

    python3 scripts/make_fuzzylite_fixture.py            # write tests/data/fuzzylite_gains.json
    python3 scripts/make_fuzzylite_fixture.py --bench    # print pyfuzzylite's median time (JSON)

pyfuzzylite pins numpy below 2, so it lives in its own venv, ``.venv-fuzzylite`` (created here
with the running python3 from requirements/fuzzylite.txt if missing); this script re-executes
itself there. The fixture embeds the rule base it was made from, so the test rebuilds our
engine from exactly that rule base: the same universes, singletons, Table 1 and conjunction in
both engines (constant outputs, weighted average = eq. 12), once per conjunction (min, product),
on random inputs spanning 1.5x each universe (edges saturated) plus every peak/edge combination.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
VENV = ROOT / '.venv-fuzzylite'
REQUIREMENTS = ROOT / 'requirements' / 'fuzzylite.txt'
RULES = ROOT / 'config' / 'fuzzy_rules.yaml'
FIXTURE = ROOT / 'tests' / 'data' / 'fuzzylite_gains.json'
OUTPUTS = ('kp_x', 'ki_x', 'kp_z', 'ki_z')
N_RANDOM = 10_000


def ensure_venv() -> Path:
    """Create .venv-fuzzylite if missing; return its python."""
    python = VENV / 'bin' / 'python'
    if not python.exists():
        print(f'creating {VENV.name} from {REQUIREMENTS.relative_to(ROOT)}', file=sys.stderr)
        subprocess.run([sys.executable, '-m', 'venv', str(VENV)], check=True)
        subprocess.run(
            [str(python), '-m', 'pip', 'install', '--quiet', '-r', str(REQUIREMENTS)], check=True
        )
    return python


def reexec_in_venv() -> None:
    try:
        import fuzzylite  # noqa: F401
        import yaml  # noqa: F401
    except ImportError:
        if os.environ.get('FUZZYPI_IN_FUZZYLITE_VENV'):
            sys.exit(f'{VENV} exists but cannot import fuzzylite/yaml: delete it and rerun')
        python = ensure_venv()
        env = {**os.environ, 'FUZZYPI_IN_FUZZYLITE_VENV': '1'}
        os.execve(str(python), [str(python), __file__, *sys.argv[1:]], env)


def peaks(spec: object) -> list[float]:
    if isinstance(spec, dict):
        return [float(p) for p in spec['peaks']]
    lo, hi = float(spec[0]), float(spec[1])
    return [lo + i * (hi - lo) / 4 for i in range(5)]


def input_variable(fl, name: str, p: list[float], names: list[str]):
    """Five triangles with neighbouring feet; shoulders open to +-inf (saturating edges)."""
    inf = float('inf')
    feet = [-inf, *p, inf]
    terms = [fl.Triangle(names[i], feet[i], p[i], feet[i + 2]) for i in range(5)]
    return fl.InputVariable(name=name, minimum=p[0], maximum=p[-1], lock_range=False, terms=terms)


def build_engine(cfg: dict, conjunction: str):
    import fuzzylite as fl

    names = list(cfg['set_names'])
    s_univ = cfg['inputs']['s']['universe']
    inputs = [
        input_variable(fl, 's_x', peaks(s_univ['x']), names),
        input_variable(fl, 's_z', peaks(s_univ['z']), names),
        input_variable(fl, 's_dot', peaks(cfg['inputs']['s_dot']['universe']), names),
    ]
    outputs = []
    for out in OUTPUTS:
        vals = [float(v) for v in cfg['outputs'][out]]
        outputs.append(
            fl.OutputVariable(
                name=out,
                minimum=min(vals),
                maximum=max(vals),
                lock_range=False,
                lock_previous=False,
                default_value=fl.nan,
                aggregation=None,
                defuzzifier=fl.WeightedAverage(type='TakagiSugeno'),
                terms=[fl.Constant(names[i], vals[i]) for i in range(5)],
            )
        )
    rules = []
    for ell, row in enumerate(cfg['rules']):  # rows = s_dot sets, columns = s sets (Table 1)
        for j, out_set in enumerate(row):
            for axis in ('x', 'z'):
                rules.append(
                    fl.Rule.create(
                        f'if s_{axis} is {names[j]} and s_dot is {names[ell]} '
                        f'then kp_{axis} is {out_set} and ki_{axis} is {out_set}'
                    )
                )
    tnorm = {'min': fl.Minimum(), 'product': fl.AlgebraicProduct()}[conjunction]
    block = fl.RuleBlock(
        name='gains',
        conjunction=tnorm,
        disjunction=None,
        implication=None,
        activation=fl.General(),
        rules=rules,
    )
    return fl.Engine(
        name='fuzzypi_gains', input_variables=inputs, output_variables=outputs, rule_blocks=[block]
    )


def evaluate(engine, s_x: float, s_z: float, s_dot: float) -> list[float]:
    engine.input_variable('s_x').value = s_x
    engine.input_variable('s_z').value = s_z
    engine.input_variable('s_dot').value = s_dot
    engine.process()
    # fuzzylite 8 keeps values as numpy arrays (shape (1,) here).
    return [float(engine.output_variable(o).value.item()) for o in OUTPUTS]


def sample_inputs(cfg: dict, rng: random.Random) -> list[list[float]]:
    s_univ = cfg['inputs']['s']['universe']
    axes = [peaks(s_univ['x']), peaks(s_univ['z']), peaks(cfg['inputs']['s_dot']['universe'])]

    def special(p: list[float]) -> list[float]:
        span = p[-1] - p[0]
        return [p[0] - span, p[0] - 1e-12, *p, p[-1] + 1e-12, p[-1] + span, 0.0]

    cases = [
        [a, b, c] for a in special(axes[0]) for b in special(axes[1]) for c in special(axes[2])
    ]
    for _ in range(N_RANDOM):
        row = []
        for p in axes:
            mid, half = (p[0] + p[-1]) / 2, (p[-1] - p[0]) / 2
            row.append(float(f'{rng.uniform(mid - 1.5 * half, mid + 1.5 * half):.9g}'))
        cases.append(row)
    return cases


def make_fixture(cfg: dict) -> dict:
    import fuzzylite as fl

    rng = random.Random(20261213)
    inputs = sample_inputs(cfg, rng)
    cases = {}
    for conjunction in ('min', 'product'):
        engine = build_engine(cfg, conjunction)
        cases[conjunction] = [evaluate(engine, *row) for row in inputs]
    return {
        'generator': 'scripts/make_fuzzylite_fixture.py',
        'pyfuzzylite': fl.__version__,
        'outputs': list(OUTPUTS),
        'rule_base': cfg,
        'inputs': inputs,
        'expected': cases,
    }


def bench(cfg: dict, repeat: int) -> dict:
    """Median wall time of one evaluation of all four gains (one engine.process())."""
    import fuzzylite as fl

    engine = build_engine(cfg, cfg.get('conjunction', 'min'))
    rng = random.Random(1)
    points = sample_inputs(cfg, rng)[-repeat:]
    for row in points[:50]:
        evaluate(engine, *row)
    samples = []
    for row in points:
        t0 = time.perf_counter_ns()
        evaluate(engine, *row)
        samples.append(time.perf_counter_ns() - t0)
    samples.sort()
    return {
        'engine': f'pyfuzzylite {fl.__version__}',
        'median_us': samples[len(samples) // 2] / 1e3,
        'repeat': len(samples),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--rules', type=Path, default=RULES, help='rule base YAML')
    parser.add_argument('--out', type=Path, default=FIXTURE, help='fixture file to write')
    parser.add_argument('--bench', action='store_true', help='time pyfuzzylite, print JSON')
    parser.add_argument('--repeat', type=int, default=1000, help='evaluations timed by --bench')
    args = parser.parse_args()
    reexec_in_venv()
    import yaml

    cfg = yaml.safe_load(args.rules.read_text())
    if args.bench:
        print(json.dumps(bench(cfg, args.repeat)))
        return
    fixture = make_fixture(cfg)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(fixture, separators=(',', ':')) + '\n')
    n = len(fixture['inputs'])
    print(
        f'wrote {args.out.relative_to(ROOT)}: {n} inputs x {len(fixture["expected"])} '
        f'conjunctions, pyfuzzylite {fixture["pyfuzzylite"]}'
    )


if __name__ == '__main__':
    main()
