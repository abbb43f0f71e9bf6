"""Table 2 and the fair baseline on the engines the bags were not recorded on, by the batch runner.

The report's Table 2 comes from the bags ``make demo`` recorded on one physics engine
(config/sim.yaml's, or ``run_experiment --engine``'s). The same cases on every other engine run
here, in process, with :func:`fuzzypi_experiments.batch.simulate_case`: the same core classes as
the lockstep graph, whose numbers equal the graph's bit for bit (``test_experiment.py``,
``test_mujoco_graph.py``), so these are the numbers a graph run on that engine would record.
The runs are the experiment's cases and the tuned ones whose bags are there (``tuned:``, the
fair baseline), each for the experiment's duration; no noise reaches them, so they are the same
on every call.

``table2.json`` holds them under ``other_engines``: engine -> {``source``, ``ours`` (as Table 2's
``ours``), ``tuned`` (as its ``tuned``)}, beside ``engine``, the bags' engine.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

from fuzzypi_sim.config import ENGINES
from fuzzypi_sim.settle_cache import SettleCache

from fuzzypi_experiments.batch import CasePool, default_engine, simulate_cases
from fuzzypi_experiments.experiment import Case
from fuzzypi_experiments.paper_metrics import mean_abs_deviation
from fuzzypi_experiments.runs import AnalysisError

SOURCE = 'batch'  # table2.json's other_engines.<engine>.source: run in process, not recorded


def parse_engines(text: str, bags_engine: str | None = None) -> tuple[str, tuple[str, ...]]:
    """``--engines a,b`` and ``--bags-engine``: (the bags' engine, the other engines to run), in
    the order given. The bags' engine (None: config/sim.yaml's) must be among them."""
    engines = tuple(e.strip() for e in text.split(',') if e.strip())
    unknown = [e for e in engines if e not in ENGINES]
    if not engines or unknown or len(set(engines)) != len(engines):
        raise AnalysisError(
            f'--engines: expected distinct engines of {list(ENGINES)} separated by commas, '
            f'got {text!r}'
        )
    bags = default_engine() if bags_engine is None else bags_engine
    if bags not in ENGINES:
        raise AnalysisError(f'--bags-engine: expected one of {list(ENGINES)}, got {bags!r}')
    if bags not in engines:
        raise AnalysisError(
            f"--engines {text}: leaves out {bags}, the bags' engine (Table 2 is read from the "
            'bags; --bags-engine names another)'
        )
    return bags, tuple(e for e in engines if e != bags)


def deviations(
    cases: Sequence[Case],
    duration: float,
    metric_start: float,
    engine: str | None,
    settle_cache: SettleCache | None = None,
    log: Callable[[str], None] | None = None,
    progress: Callable[[str, float, float], None] | None = None,
    done: Callable[[Case, float, Mapping[str, float]], str] | None = None,
    pool: CasePool | None = None,
) -> dict[str, dict[str, dict[str, float]]]:
    """Table 2's metric of each case run in process on ``engine`` (None: config/sim.yaml's):
    condition -> controller -> axis -> mean abs(desired - measured) from ``metric_start`` [m].
    ``progress(name, t, duration)`` is told the sim time as a run goes; ``log`` gets a line per
    case, ``done(case, wall_s, deviation)``'s if given; ``pool``: the worker processes to run
    them in (``batch.simulate_cases``; None: this process)."""
    name = default_engine() if engine is None else engine
    out: dict[str, dict[str, dict[str, float]]] = {}

    def show(run_name: str, t: float) -> None:
        if progress is not None:
            progress(run_name, t, duration)

    runs = simulate_cases(
        cases, duration, engine=engine, pool=pool, settle_cache=settle_cache, progress=show
    )
    for case, run in zip(cases, runs, strict=True):
        if run.series.t[-1] + 1e-9 < duration:
            raise AnalysisError(
                f'{case.name} on {name}: the run stopped at {run.series.t[-1]:.3f} s of '
                f'{duration} s (the robot fell)'
            )
        dev = mean_abs_deviation(run.series, metric_start)
        out.setdefault(case.condition, {})[case.controller] = dev
        if log is not None:
            log(
                done(case, run.wall, dev)
                if done is not None
                else f'{case.condition:>8} {case.controller:>8} on {name} ({SOURCE}, '
                f'{run.wall:.1f} s): ' + '  '.join(f'{a}={v:.5f} m' for a, v in dev.items())
            )
    return out


def engine_table(
    cases: Sequence[Case],
    tuned: Sequence[Case],
    tuned_files: Mapping[str, Any],
    duration: float,
    metric_start: float,
    engine: str,
    log: Callable[[str], None] | None = None,
    pool: CasePool | None = None,
) -> dict[str, Any]:
    """table2.json's ``other_engines.<engine>``: the experiment's ``cases`` and the ``tuned``
    ones (their files ``tuned_files``, experiment.yaml's ``tuned:``) run on ``engine``, every
    stance settled once per process (``pool``: the worker processes to run them in)."""
    with SettleCache() as cache:
        ours = deviations(cases, duration, metric_start, engine, cache, log, pool=pool)
        tuned_ours = deviations(tuned, duration, metric_start, engine, cache, log, pool=pool)
    return {
        'source': SOURCE,
        'ours': ours,
        'tuned': {'files': dict(tuned_files), 'ours': tuned_ours},
    }
