"""``analyze``: Table 2 and Figs. 6-10 from the recorded bags, and nothing else.

    analyze --bags bags --out results [--experiment config/experiment.yaml]
            [--docs DIR [--readme README.md]] [--tuned-runs batch|bags|none]
            [--estimated-runs batch|bags|none] [--duration S]
            [--engines pybullet,mujoco] [--bags-engine pybullet]

Wires the parts: the runs of the experiment file read from ``bags/<condition>_<controller>/``
(``runs``), Table 2's metric, the mean absolute deviation from the desired trajectory from
``metric_start`` into the motion to its end, per axis, in metres (``metrics``), the figures
(``figures``) and the report (``report``), all written into ``--out``. With ``--docs``, also the
generated results pages (``results_pages``: ``DIR/experiment.md``, ``DIR/experiment.json``);
with ``--readme`` besides, that README's generated headline block from them (and from
``DIR/study_default.json``, a study's summary, where it is there). ``--engines`` (default:
every engine): Table 2 and the fair baseline also on each engine the bags were not recorded on
(``--bags-engine``, default config/sim.yaml's), by the batch runner (``engine_tables``).

``--tuned-runs`` says where the experiment file's ``tuned`` and ``compensated`` sections come
from: ``batch`` (the default, what ``make demo`` does) runs their cases here, in process, with
:func:`fuzzypi_experiments.batch.simulate_case` on the parameters the graph gives them
(``batch.case_parameters``: the node files, then the case's parameter file) and on the bags'
engine: the numbers a lockstep graph run records, bit for bit (tests/test_experiment.py), with
no bag; ``bags`` reads the bags of ``run_experiment --tuned-as-graph`` where they are there;
``none`` leaves both sections empty (``run_experiment --no-tuned``). ``--estimated-runs`` says
the same of the runs on the estimated torso state (``estimator``: sim_node ``torso_state:
estimator``, estimator_node between it and the controllers): ``batch`` (the default) runs them
here with estimator_node's core in the loop, the graph run's numbers bit for bit
(tests/test_experiment.py); ``bags`` reads ``run_experiment --estimated-as-graph``'s bags.
``--duration``: the sim s of those in-process runs (default: the experiment file's;
``run_experiment --duration`` passes its own).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

from fuzzypi_sim.config import ENGINES
from fuzzypi_sim.settle_cache import SettleCache

from fuzzypi_experiments.batch import CasePool, collector_paused, default_engine, simulate_cases
from fuzzypi_experiments.engine_parity import measure as measure_parity
from fuzzypi_experiments.engine_parity import write_pages as write_parity_pages
from fuzzypi_experiments.engine_tables import deviations, engine_table, parse_engines
from fuzzypi_experiments.estimator_accuracy import load_comparison
from fuzzypi_experiments.experiment import (
    COMPENSATED,
    TUNED,
    Case,
    estimated_cases,
    experiment_cases,
    tuned_cases,
)
from fuzzypi_experiments.figures import write_figures
from fuzzypi_experiments.paper_metrics import estimate_table, mean_abs_deviation, table2
from fuzzypi_experiments.params import resolve_path
from fuzzypi_experiments.parity_figures import MEASURED, as_json
from fuzzypi_experiments.report import write_report
from fuzzypi_experiments.results_pages import (
    ResultsPageError,
    Stamp,
    make_stamp,
    update_readme,
    write_pages,
)
from fuzzypi_experiments.runs import AnalysisError, RunSeries, load_runs

STUDY_SUMMARY = 'study_default.json'  # in the docs folder: the default study's summary.json
# --estimated-runs, --tuned-runs: where table2.json's estimate, tuned and compensated sections
# come from (their `source`)
BATCH, BAGS, NONE = 'batch', 'bags', 'none'
RUN_SOURCES = (BATCH, BAGS, NONE)


def batch_deviations(
    cases: Sequence[Case],
    duration: float,
    metric_start: float,
    engine: str | None = None,
    log: Callable[[str], None] | None = None,
    progress: Callable[[str, float, float], None] | None = None,
    pool: CasePool | None = None,
) -> dict[str, dict[str, dict[str, float]]]:
    """Table 2's metric of each case run in process (``batch.simulate_case``, ``engine``: the
    sim's, None: config/sim.yaml's) for ``duration`` s: condition -> controller -> axis -> m.
    ``progress(name, t, duration)`` is told the sim time as a run goes, ``log`` each result;
    ``pool``: the worker processes to run them in (None: this process)."""

    def done(case: Case, wall: float, dev: Mapping[str, float]) -> str:
        return (
            f'[{case.name}] done: {duration:g} s of sim time in process (batch, no bag) '
            f'in {wall:.1f} s: ' + '  '.join(f'{a}={v:.5f} m' for a, v in dev.items())
        )

    with SettleCache() as cache:
        return deviations(
            cases, duration, metric_start, engine, cache, log, progress, done, pool
        )  # fmt: skip


def batch_estimated(
    cases: Sequence[Case],
    duration: float,
    engine: str | None = None,
    log: Callable[[str], None] | None = None,
    progress: Callable[[str, float, float], None] | None = None,
    pool: CasePool | None = None,
) -> tuple[dict[Case, RunSeries], dict[str, dict]]:
    """The runs on the estimated torso state in process (``batch.simulate_case``: estimator_node's
    core between the sim and the controllers, the numbers of the graph run bit for bit), each
    for ``duration`` s on ``engine`` (``pool``: the worker processes to run them in): each case's
    series and the estimator's accuracy by run."""
    series: dict[Case, RunSeries] = {}
    accuracy: dict[str, dict] = {}

    def show(name: str, t: float) -> None:
        if progress is not None:
            progress(name, t, duration)

    with SettleCache() as cache:
        runs = simulate_cases(
            cases, duration, engine=engine, pool=pool, settle_cache=cache, progress=show
        )
        for case, run in zip(cases, runs, strict=True):
            if run.torso is None:
                raise AnalysisError(f'{case.name}: not a run on the estimated torso state')
            series[case], accuracy[case.name] = run.series, run.torso.accuracy()
            if log is not None:
                a = accuracy[case.name]
                log(
                    f'[{case.name}] done: {duration:g} s of sim time in process (batch, no bag) '
                    f'in {run.wall:.1f} s: torso position error max {a["position_max_mm"]:.3f} mm'
                )
    return series, accuracy


def analyse(
    bags: Path,
    out: Path,
    experiment_file: Path,
    estimated_runs: str = BATCH,
    docs: Path | None = None,
    readme: Path | None = None,
    other_engines: Sequence[str] = (),
    bags_engine: str | None = None,
    log: Callable[[str], None] | None = None,
    tuned_runs: str = BATCH,
    duration: float | None = None,
    progress: Callable[[str, float, float], None] | None = None,
    jobs: int = 1,
    parity: Path | str | None = None,
) -> dict:
    """Read the experiment's bags; write table2.json, the figures and report.md into ``out``.

    The runs on the estimated torso state (``<run>_estimated``) go into table2.json's
    ``estimate``, those of the tuned controllers (``tuned:``, ``compensated:``) into its
    ``tuned`` and ``compensated``, each with its ``source``: ``estimated_runs`` and
    ``tuned_runs`` ``batch`` runs them in process for ``duration`` s (None: the experiment
    file's) on the bags' engine (``progress``, ``log``: told how they go), ``bags`` reads their
    bags where they are there, ``none`` runs none; ``jobs``: the worker processes of the
    in-process runs (``batch.simulate_cases``). ``parity``: the report's engine parity table
    (table2.json's ``engine_parity``): ``MEASURED`` measures it here (``engine_parity``'s cases,
    and with ``docs`` its page there too), a path shows that page of ``make parity`` where it is
    there, None: none.
    ``docs``: also write the results pages there; ``readme`` (with ``docs``): rewrite its
    generated headline from them. ``other_engines``: the experiment's cases and the tuned ones
    whose bags are there run again on each, in process (``engine_tables``), into table2.json's
    ``other_engines`` beside ``engine``, the bags' (``bags_engine``, None: config/sim.yaml's);
    ``log`` is told each of those runs."""
    if readme is not None and docs is None:
        raise ResultsPageError(f'{readme}: the headline is made from the results pages: give docs')
    for key, value in (('estimated_runs', estimated_runs), ('tuned_runs', tuned_runs)):
        if value not in RUN_SOURCES:
            raise AnalysisError(f'{key}: expected one of {list(RUN_SOURCES)}, got {value!r}')
    cases, experiment = experiment_cases(str(experiment_file))
    conditions = list(experiment['conditions'])
    controllers = list(experiment['controllers'])
    metric_start = float(experiment['metric_start'])
    runs = load_runs(bags, [case.name for case in cases])
    table = table2(runs, conditions, controllers, metric_start, experiment.get('paper_table2', {}))
    # every in-process run below in the same workers: each settles a stance once
    with CasePool(jobs) as pool:
        run_duration = float(experiment['duration']) if duration is None else float(duration)
        # The runs on the estimated torso state: in process, or from their bags where they are
        # there, or none.
        wanted = estimated_cases(cases, experiment) if estimated_runs != NONE else []
        if estimated_runs == BATCH:
            series, accuracy = batch_estimated(
                wanted, run_duration, bags_engine, log, progress, pool
            )
        else:
            found = [c for c in wanted if (bags / c.name).is_dir()]
            runs_found = load_runs(bags, [c.name for c in found])
            series = {c: runs_found[c.name] for c in found}
            accuracy = {c.name: load_comparison(bags / c.name).accuracy() for c in found}
        table['estimate'] = estimate_table(
            table['ours'],
            {(c.condition, c.controller): run for c, run in series.items()},
            accuracy,
            metric_start,
        )
        table['estimate']['source'] = estimated_runs
        # The study-tuned controllers (experiment.yaml tuned: and compensated:): in process, or
        # from their bags where they are there, or none.
        for section in (TUNED, COMPENSATED):
            files = dict(experiment.get(section) or {})
            table[section] = {'files': files, 'ours': {}, 'source': tuned_runs}
            if tuned_runs == BATCH:
                table[section]['ours'] = batch_deviations(
                    tuned_cases(experiment, section),
                    run_duration,
                    metric_start,
                    bags_engine,
                    log,
                    progress,
                    pool,
                )
            elif tuned_runs == BAGS:
                found = [c for c in tuned_cases(experiment, section) if (bags / c.name).is_dir()]
                found_runs = load_runs(bags, [c.name for c in found])
                for c in found:
                    deviation = mean_abs_deviation(found_runs[c.name], metric_start)
                    table[section]['ours'].setdefault(c.condition, {})[c.controller] = deviation
        if other_engines:
            recorded = table[TUNED]['ours']  # the tuned runs of this analysis
            tuned = [
                c
                for c in tuned_cases(experiment, TUNED)
                if c.controller in recorded.get(c.condition, {})
            ]
            table['engine'] = default_engine() if bags_engine is None else bags_engine
            table['other_engines'] = {
                engine: engine_table(
                    cases,
                    tuned,
                    table[TUNED]['files'],
                    run_duration,
                    metric_start,
                    engine,
                    log,
                    pool,
                )
                for engine in other_engines
            }
    if parity == MEASURED:
        figures = measure_parity(log=log or (lambda _: None))
        table['engine_parity'] = {'source': MEASURED, 'figures': as_json(figures)}
        if docs is not None:
            write_parity_pages(figures, docs)
    else:
        table['engine_parity'] = None if parity is None else read_parity(Path(parity))
    out.mkdir(parents=True, exist_ok=True)
    (out / 'table2.json').write_text(json.dumps(table, indent=2, sort_keys=True) + '\n')
    figures = write_figures(runs, conditions, controllers, out, metric_start)
    write_report(table, runs, experiment, figures, out)
    if docs is not None:
        _, experiment_json = write_pages(table, docs, make_stamp(resolve_path('.')))
        if readme is not None:
            study = docs / STUDY_SUMMARY
            update_readme(readme, experiment_json, study if study.is_file() else None)
    return table


_drawn = [0]  # width of the progress line on the terminal (0: none drawn)


def _progress(name: str, t: float, duration: float) -> None:
    """``[run] sim time t / d s (in-process batch)`` drawn in place, as run_experiment's is."""
    line = f'[{name}] sim time {t:5.2f} / {duration:g} s (in-process batch)'
    sys.stdout.write('\r' + line.ljust(_drawn[0]))
    sys.stdout.flush()
    _drawn[0] = len(line)


def read_parity(path: Path) -> dict | None:
    """``make parity``'s JSON page (engine_parity --docs): its figures and stamp, and the file
    (relative to the project where it is in it); None where there is no such file."""
    if not path.is_file():
        return None
    try:
        data = json.loads(path.read_text())
        figures, stamp = data['figures'], data['stamp']
    except (json.JSONDecodeError, KeyError, TypeError) as exc:
        raise AnalysisError(f'{path}: not an engine_parity page: {exc!r}') from exc
    if not isinstance(stamp, dict):
        raise AnalysisError(f'{path}: not an engine_parity page: its stamp is {stamp!r}')
    root = resolve_path('.')
    shown = path.relative_to(root) if path.is_relative_to(root) else path
    made = Stamp.from_dict(stamp).line('make parity')
    return {'source': str(shown), 'figures': figures, 'stamp': stamp, 'made': made}


def parity_source(text: str) -> Path | str | None:
    """``--parity``: ``MEASURED``, ``none`` (None) or the path of a page."""
    if text == MEASURED:
        return MEASURED
    return None if text == NONE else resolve_path(text)


def in_process_jobs(asked: int | None, experiment_file: Path) -> int:
    """``--jobs`` as asked (at least 1), else the experiment file's ``jobs`` capped at the CPUs
    this process may run on."""
    if asked is not None:
        if asked < 1:
            raise AnalysisError(f'--jobs must be >= 1, got {asked}')
        return asked
    jobs = experiment_cases(str(experiment_file))[1].get('jobs', 1)
    return max(1, min(int(jobs), len(os.sched_getaffinity(0))))


def _say(text: str) -> None:
    """``text`` on a line of its own, the progress line cleared first."""
    if _drawn[0]:
        sys.stdout.write('\r' + ' ' * _drawn[0] + '\r')
        _drawn[0] = 0
    print(text, flush=True)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description='Table 2 and Figs. 6-10 from recorded bags.')
    parser.add_argument('--bags', default='bags', help='folder holding <condition>_<controller>/')
    parser.add_argument('--out', default='results', help='where table2.json, report.md, PNGs go')
    parser.add_argument('--experiment', default='config/experiment.yaml')
    parser.add_argument(
        '--estimated-runs',
        choices=RUN_SOURCES,
        default=BATCH,
        help="the experiment file's runs on the estimated torso state: batch (default) runs them "
        'here in process, the numbers of a graph run, no bag; bags reads the bags of '
        'run_experiment --estimated-as-graph; none: no such runs',
    )
    parser.add_argument(
        '--no-estimator',
        dest='estimated_runs',
        action='store_const',
        const=NONE,
        help='the same as --estimated-runs none',
    )
    parser.add_argument(
        '--docs',
        help='also write the results pages experiment.md and experiment.json into this folder',
    )
    parser.add_argument(
        '--readme',
        help='with --docs: rewrite the generated headline block of this README from them',
    )
    parser.add_argument(
        '--engines',
        default=','.join(ENGINES),
        help='Table 2 and the fair baseline on these engines (comma-separated; default: '
        "%(default)s): the bags' from the bags, every other by the batch runner",
    )
    parser.add_argument(
        '--bags-engine',
        choices=ENGINES,
        help="the engine the bags were recorded on (default: config/sim.yaml's)",
    )
    parser.add_argument(
        '--tuned-runs',
        choices=RUN_SOURCES,
        default=BATCH,
        help="the experiment file's tuned and compensated runs: batch (default) runs them here "
        'in process, the numbers of a graph run, no bag; bags reads the bags of run_experiment '
        '--tuned-as-graph; none: no such runs',
    )
    parser.add_argument(
        '--duration',
        type=float,
        metavar='S',
        help="sim s of the in-process runs (default: the experiment file's)",
    )
    parser.add_argument(
        '--parity',
        default='docs/results/engine_parity.json',
        metavar='FILE|measure|none',
        help="the report's engine parity table: make parity's JSON page where it is there "
        "(default: %(default)s), 'measure' (engine_parity's cases run here, ~25 s; with --docs "
        "its page written there too) or 'none'",
    )
    parser.add_argument(
        '--jobs',
        type=int,
        metavar='N',
        help="worker processes of the in-process runs (default: the experiment file's `jobs`, at "
        'most one per CPU)',
    )
    args = parser.parse_args(argv)
    if args.readme and not args.docs:
        parser.error('--readme needs --docs (the headline is made from the results pages)')
    try:
        bags_engine, others = parse_engines(args.engines, args.bags_engine)
    except AnalysisError as exc:
        parser.error(str(exc))
    try:
        with collector_paused():  # the batch runs' many small containers (batch.py)
            table = analyse(
                resolve_path(args.bags),
                resolve_path(args.out),
                resolve_path(args.experiment),
                args.estimated_runs,
                docs=resolve_path(args.docs) if args.docs else None,
                readme=resolve_path(args.readme) if args.readme else None,
                other_engines=others,
                bags_engine=bags_engine,
                log=_say,
                tuned_runs=args.tuned_runs,
                duration=args.duration,
                progress=_progress,
                jobs=in_process_jobs(args.jobs, resolve_path(args.experiment)),
                parity=parity_source(args.parity),
            )
    except (AnalysisError, ResultsPageError, OSError) as exc:
        print(f'analyze: error: {exc}', file=sys.stderr)
        return 1
    for condition, by_controller in table['ours'].items():
        for controller, dev in by_controller.items():
            print(
                f'{condition:>8} {controller:>8}: '
                + '  '.join(f'{a}={v:.5f} m' for a, v in dev.items())
            )
    for condition, by_controller in table['estimate']['ours'].items():
        for controller, dev in by_controller.items():
            print(
                f'{condition:>8} {controller:>8} on the estimated torso state: '
                + '  '.join(f'{a}={v:.5f} m' for a, v in dev.items())
            )
    print(f'analyze: wrote {args.out}/table2.json, report.md and figures')
    if args.docs:
        print(f'analyze: wrote {args.docs}/experiment.md and experiment.json')
    if args.readme:
        print(f'analyze: rewrote the generated headline of {args.readme}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
