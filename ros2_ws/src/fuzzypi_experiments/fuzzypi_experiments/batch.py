"""The experiment in one process: the same core classes as the graph, no ROS in between.

One control step k here is exactly what the lockstep graph does with step k: the world's state k
(``HumanoidWorld.state()``), stamped ``k * control_period`` in integer ns, goes through
``fuzzypi_control.control_step.ControlStep`` - the very ``IKStep`` and ``ControllerStep`` that
``ik_node`` and ``fuzzy_pi_node`` run, with the values their messages would carry - and its joint
velocities through what ``sim_node`` does with ``/arm_controller/commands`` (``check_command``,
then the plant's ``step``: ``HumanoidWorld`` or, ``engine: mujoco``, ``MujocoWorld``).

Every value crosses the graph as an IEEE double (CDR float64), so a lockstep graph run and a
batch run of the same case give identical numbers; the parameters come from the same YAML files
through ``params.node_parameters``. The run ends as the
graph's does: the sim stops after ``duration`` and the controller answers that last state too.

Two ways to say what runs:

* the paper's experiment (config/experiment.yaml: its conditions x controllers), Table 2's
  deviation per run to ``--out`` (results/batch.json)::

    batch_run [--only no_mass_pi] [--duration 10] [--out results/batch.json]
              [--momentum-input none]   # an ablation: the fuzzy s-dot input held at ZO
              [--engine mujoco]         # the physics engine (default: config/sim.yaml's)

* scenarios (:mod:`fuzzypi_experiments.scenario`), each with each controller of the experiment
  file (or those named by ``--controller``), one row per run with every metric of
  :mod:`fuzzypi_experiments.run_metrics` to ``--out`` (results/scenario_runs.json) and the same
  rows as CSV beside it::

    batch_run --scenario config/scenarios [more files or folders] [--controller pi ...]
              [--out results/scenario_runs.json]
"""

from __future__ import annotations

import argparse
import csv
import gc
import json
import math
import multiprocessing as mp
import multiprocessing.util as mp_util
import sys
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import closing, contextmanager
from dataclasses import dataclass
from multiprocessing.pool import Pool
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from fuzzypi_common.frames import torso_pitch
from fuzzypi_common.stamps import period_ns as stamps_period_ns
from fuzzypi_common.stamps import seconds
from fuzzypi_control.config import (
    controller_step,
    fuzzy_pi_parameters,
    ik_step,
    read_documents,
    read_urdf,
    robot_parameters,
)
from fuzzypi_control.control_step import ControlStep
from fuzzypi_control.estimator import Estimate, EstimatorStep, estimator_step
from fuzzypi_sim.commands import check_command
from fuzzypi_sim.config import ENGINES, WorldConfig
from fuzzypi_sim.plants import humanoid_world
from fuzzypi_sim.settle_cache import SettleCache

from fuzzypi_experiments.estimator_accuracy import TorsoComparison
from fuzzypi_experiments.experiment import Case, experiment_cases
from fuzzypi_experiments.paper_metrics import mean_abs_deviation
from fuzzypi_experiments.params import node_parameters, resolve_path
from fuzzypi_experiments.run_metrics import COLUMNS, PlantSeries, arm_limits, run_metrics
from fuzzypi_experiments.runs import RunSeries, axis_series
from fuzzypi_experiments.scenario import ArmStart, Scenario, load_scenario, scenario_files

ROBOT = 'config/robot.yaml'
NODE_FILES = {
    'sim_node': (ROBOT, 'config/sim.yaml'),
    'ik_node': (ROBOT, 'config/ik.yaml'),
    'fuzzy_pi_node': (ROBOT, 'config/fuzzy_pi.yaml'),
    'estimator_node': (ROBOT, 'config/estimator.yaml'),
}
ESTIMATED_TWIST = '/torso/twist'  # ik_node's torso_twist_topic for the estimator's twist
RUN_COLUMNS = {
    'scenario': 'scenario name',
    'controller': 'controller name (the experiment file)',
    'seed': 'noise seed',
    'expect_fall': 'true if the scenario is meant to make the robot fall',
    'duration': 's of sim time run',
    'steps': 'control steps (states) of the run',
    'wall_s': 's of wall time, world building and settling included',
    'rtf': 'sim s per wall s',
}


@dataclass(frozen=True)
class BatchRun:
    """One run in process: the controller's series, the driver's series and the world's config."""

    series: RunSeries
    plant: PlantSeries
    world: WorldConfig
    wall: float  # [s]
    torso: TorsoComparison | None = None  # a run on the estimate: the estimate beside the truth


def simulate(
    name: str,
    sim: Mapping[str, Any],
    ik: Mapping[str, Any],
    ctl: Mapping[str, Any],
    duration: float,
    progress: Callable[[float], None] | None = None,
    documents: Mapping[str, str] | None = None,
    settle_cache: SettleCache | None = None,
    estimator: Mapping[str, Any] | None = None,
) -> BatchRun:
    """Run the closed loop for ``duration`` sim seconds on flat node parameters (``documents``:
    fuzzy_pi_node's rules and trajectory texts, else read from its parameters). Runs given one
    ``settle_cache`` settle each stance once (:class:`fuzzypi_sim.settle_cache.SettleCache`).
    ``estimator``: estimator_node's flat parameters, for a run on the estimated torso state (the
    graph's sim_node ``torso_state: estimator``): the controllers answer the estimate made from
    what the driver publishes, as ``estimator_node`` makes it, instead of the sim's truth."""
    start = time.monotonic()
    control = ControlStep(ik_step(ik), controller_step(ctl, documents))
    period_ns = stamps_period_ns(sim['control_period'])
    stop_ns = stamps_period_ns(duration)
    config = WorldConfig.from_parameters(sim)
    estimate = None
    if estimator is not None:
        estimate = estimator_step(estimator, read_urdf(robot_parameters(estimator)))
    twist_estimated = ik.get('torso_twist_topic') == ESTIMATED_TWIST
    compensating = control.ik.compensation is not None
    steps: list[tuple] = []
    torso: list[tuple] = []  # (truth, estimate) of a run on the estimate
    with closing(humanoid_world(config, settle_cache)) as world:
        limits = np.asarray(world.velocity_limits, dtype=float)
        index = {n: i for i, n in enumerate(world.joint_names)}
        arm = [index[j] for j in config.arm_joints]
        state = world.state()
        step = 0
        while True:
            stamp_ns = step * period_ns
            if estimate is None:  # the floats the messages carry (tolist: the same values)
                pose = (state.torso_position.tolist(), state.torso_orientation.tolist())
                h = state.angular_momentum.tolist()
                # the sim's truth, as /torso/twist and /truth/torso/twist carry it here
                twist = tuple(v.tolist() for v in state.torso_twist) if compensating else None
            else:
                e = _estimate(estimate, stamp_ns, state)
                pose = (e.position.tolist(), e.orientation.tolist())
                h = e.angular_momentum.tolist()
                twist = None  # ik_node's torso_twist_topic: the estimate's, or the sim's truth
                if compensating:
                    seen = (e.velocity, e.angular_velocity)
                    if not twist_estimated:
                        seen = state.torso_twist
                    twist = tuple(v.tolist() for v in seen)
                torso.append((state, e))
            result = control.step(
                stamp_ns, state.joint_names, state.positions.tolist(), *pose, h, twist
            )
            steps.append((stamp_ns, state, h, result.output, result.answer.qdot, pose[0]))
            if stamp_ns >= stop_ns or state.fallen:
                break
            check = check_command(result.answer.qdot, limits)
            state = world.step(check.velocities)
            step += 1
            if progress is not None and step % 250 == 0:
                progress(seconds(step * period_ns))
    return BatchRun(
        _series(name, steps),
        _plant(steps, arm),
        config,
        time.monotonic() - start,
        _comparison(torso) if torso else None,
    )


def _estimate(estimate: EstimatorStep, stamp_ns: int, state) -> Estimate:
    """estimator_node's answer to one state: its ``/joint_states``, then its ``/imu/torso``
    (the floats those messages carry; the IMU in the estimator's own frame)."""
    estimate.joint_state(stamp_ns, state.joint_names, state.positions, state.velocities)
    e = estimate.imu(
        stamp_ns,
        estimate.imu_frame,
        state.torso_orientation.tolist(),
        state.imu_angular_velocity.tolist(),
    )
    if e is None:  # both halves of the stamp are in: an estimate or a RejectedInputError
        raise RuntimeError(f'estimator: no estimate at {stamp_ns} ns')
    return e


def _comparison(torso: list[tuple]) -> TorsoComparison:
    truth, estimate = zip(*torso, strict=True)
    return TorsoComparison(
        np.array([s.torso_position for s in truth]),
        np.array([s.torso_orientation for s in truth]),
        np.array([s.angular_momentum for s in truth]),
        np.array([e.position for e in estimate]),
        np.array([e.orientation for e in estimate]),
        np.array([e.angular_momentum for e in estimate]),
    )


@contextmanager
def collector_paused() -> Iterator[None]:
    """Python's cyclic garbage collector paused, for a program whose loop runs batch runs: every
    step allocates containers that live to the run's end (its states and outputs), which the
    collector would traverse again and again to free nothing. The program's choice (its
    ``main``), never a library function's: the collector is the whole process's."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


def _series(name: str, steps: list[tuple]) -> RunSeries:
    outs = [s[3] for s in steps]
    stamps = np.array([seconds(s[0]) for s in steps])
    orientation = np.array([s[1].torso_orientation for s in steps])  # the IMU's
    t = np.array([o.trajectory_time for o in outs], dtype=float)
    return RunSeries(
        name=name,
        t=t,
        **axis_series(outs),
        momentum_t=stamps,
        momentum=np.array([s[2] for s in steps], dtype=float),
        pitch_t=stamps,
        pitch=torso_pitch(*(np.ascontiguousarray(c) for c in orientation.T)),
        t0=float(stamps[0] - t[0]),
        torso_position=np.array([s[5] for s in steps], dtype=float),  # what /torso/pose carried
    )


def _plant(steps: list[tuple], arm: list[int]) -> PlantSeries:
    states = [s[1] for s in steps]
    return PlantSeries(
        stamps=np.array([seconds(s[0]) for s in steps]),
        positions=np.array([s.positions for s in states]).take(arm, axis=1),
        efforts=np.array([s.efforts for s in states]).take(arm, axis=1),
        commands=np.array([s[4] for s in steps], dtype=float),
        torso_position=np.array([s.torso_position for s in states]),
        torso_orientation=np.array([s.torso_orientation for s in states]),
        cop=np.array([s.cop for s in states]),
        support=tuple(s.support_polygon for s in states),
        ee_position=np.array([s.ee_position for s in states]),
    )


def case_parameters(
    case: Case, controller_overrides: Mapping | None = None, engine: str | None = None
):
    """(sim_node, ik_node, fuzzy_pi_node) parameters of one case of the experiment (``engine``:
    the sim's physics engine, else config/sim.yaml's). A tuned case's parameter files
    (``Case.params_files``) come after the node files, as the graph gives them to ik_node and
    fuzzy_pi_node, and set its mode themselves (its controller is a name, not a mode)."""
    sim = node_parameters(
        'sim_node',
        NODE_FILES['sim_node'],
        {'payload_mass': case.payload_mass, 'torso_state': case.torso_state, **_engine(engine)},
    )
    ik = node_parameters('ik_node', (*NODE_FILES['ik_node'], *case.params_files))
    mode = {} if case.params_files else {'mode': case.controller}
    ctl = node_parameters(
        'fuzzy_pi_node',
        (*NODE_FILES['fuzzy_pi_node'], *case.params_files),
        {**mode, **dict(case.controller_parameters), **(controller_overrides or {})},
    )
    return sim, ik, ctl


def simulate_case(
    case: Case,
    duration: float,
    progress: Callable[[float], None] | None = None,
    *,
    controller_overrides: dict | None = None,
    settle_cache: SettleCache | None = None,
    engine: str | None = None,
) -> BatchRun:
    """One case of the experiment (its condition's payload, its controller) for ``duration`` sim
    seconds; its ``series`` has one row per control step, as the bag has. ``controller_overrides``
    replace fuzzy_pi_node parameters (e.g. another ``rules_path``); ``engine``: the sim's. A case
    on the estimated torso state (``Case.torso_state``) runs with estimator_node's core."""
    parameters = case_parameters(case, controller_overrides, engine)
    estimator = None
    if case.torso_state == 'estimator':  # estimator_node's parameters, as the graph gives them
        tool = {'payload_mass': case.payload_mass}
        estimator = node_parameters('estimator_node', NODE_FILES['estimator_node'], tool)
    return simulate(
        case.name, *parameters, duration, progress, settle_cache=settle_cache, estimator=estimator
    )


class CasePool:
    """Worker processes for :func:`simulate_cases`, forked from this process (its modules
    imported, nothing loaded again), each keeping a settle cache of its own for its life: a
    stance is settled once per worker, however many calls use the pool. ``jobs`` 1: no worker,
    the runs in this process. The workers start with the first runs given to them; close the
    pool (or use it as a context manager) to end them."""

    def __init__(self, jobs: int) -> None:
        self.jobs = max(1, int(jobs))
        self._pool: Pool | None = None

    def imap(self, work: list[tuple[Case, float, str | None]]) -> Iterator[BatchRun]:
        if self.jobs == 1:
            raise RuntimeError('a CasePool of one job has no workers')
        if self._pool is None:
            self._pool = mp.get_context('fork').Pool(self.jobs, initializer=_start_worker)
        return self._pool.imap(_worker_run, work)

    def close(self) -> None:
        """Let the workers finish and exit (their settle caches closed at their exit)."""
        if self._pool is not None:
            self._pool.close()
            self._pool.join()
            self._pool = None

    def __enter__(self) -> CasePool:
        return self

    def __exit__(self, kind: type[BaseException] | None, *exc: object) -> None:
        if kind is not None and self._pool is not None:
            self._pool.terminate()
        self.close()


def simulate_cases(
    cases: Sequence[Case],
    duration: float,
    *,
    engine: str | None = None,
    pool: CasePool | None = None,
    settle_cache: SettleCache | None = None,
    progress: Callable[[str, float], None] | None = None,
) -> Iterator[BatchRun]:
    """:func:`simulate_case` of each case for ``duration`` s on ``engine``, the runs in the order
    of ``cases``: in this process (``settle_cache``; ``progress(name, t)`` told each run's sim
    time), or in the workers of ``pool`` (a run is seen when it is done). The same numbers either
    way: no run depends on another, nor on the process it ran in."""
    if pool is not None and pool.jobs > 1 and len(cases) > 1:
        yield from pool.imap([(case, duration, engine) for case in cases])
        return
    for case in cases:

        def show(t: float, name: str = case.name) -> None:
            if progress is not None:
                progress(name, t)

        yield simulate_case(case, duration, show, settle_cache=settle_cache, engine=engine)


_worker_cache: list[SettleCache] = []  # the settle cache of a CasePool worker process


def _start_worker() -> None:
    cache = SettleCache()
    _worker_cache.append(cache)
    mp_util.Finalize(cache, cache.close, exitpriority=10)  # at the worker's exit


def _worker_run(work: tuple[Case, float, str | None]) -> BatchRun:
    case, duration, engine = work
    return simulate_case(case, duration, settle_cache=_worker_cache[0], engine=engine)


def simulate_scenario(
    scenario: Scenario,
    controller: str,
    controller_parameters: Mapping[str, Any],
    progress: Callable[[float], None] | None = None,
    ik_parameters: Mapping[str, Any] | None = None,
    settle_cache: SettleCache | None = None,
    engine: str | None = None,
) -> BatchRun:
    """One scenario with one controller (fuzzy_pi_node parameters, as experiment.yaml's;
    ``ik_parameters``: ik_node's beyond config/ik.yaml, e.g. ``torso_compensation``;
    ``engine``: the sim's physics engine, else the scenario's, else config/sim.yaml's)."""
    sim = node_parameters('sim_node', NODE_FILES['sim_node'], {**scenario.sim, **_engine(engine)})
    ik = node_parameters('ik_node', NODE_FILES['ik_node'], ik_parameters)
    ctl = node_parameters(
        'fuzzy_pi_node', NODE_FILES['fuzzy_pi_node'], {'mode': controller, **controller_parameters}
    )
    documents = read_documents(fuzzy_pi_parameters(ctl))
    documents['trajectory_path'] = scenario.trajectory_document
    name = f'{scenario.name}_{controller}'
    return simulate(name, sim, ik, ctl, scenario.duration, progress, documents, settle_cache)


def default_engine() -> str:
    """The physics engine config/sim.yaml gives sim_node (a run names no other)."""
    return WorldConfig.from_parameters(node_parameters('sim_node', NODE_FILES['sim_node'])).engine


def _engine(engine: str | None) -> dict[str, str]:
    """The sim_node override that picks ``engine`` (none for None)."""
    return {} if engine is None else {'engine': engine}


def metrics_row(run: BatchRun, window: tuple[float, float]) -> dict[str, object]:
    """Every metric of one batch run (:func:`fuzzypi_experiments.run_metrics.run_metrics`)."""
    urdf = resolve_path(run.world.urdf_path, 'fuzzypi_sim').read_text()
    return run_metrics(
        run.series,
        run.plant,
        arm_limits(urdf, run.world.arm_joints),
        window,
        run.world.control_period,
        run.world.fall_tilt,
        run.world.fall_height,
    )


def run_scenarios(
    files: list[Path],
    controllers: Mapping[str, Mapping[str, Any]],
    out: Path,
    log: Callable[[str], None] = print,
    settle_cache: SettleCache | None = None,
    engine: str | None = None,
) -> list[dict]:
    """Every scenario of ``files`` with every controller: the rows, also written to ``out``
    (JSON: the columns' units and the rows) and ``out`` with the suffix .csv."""
    start = ArmStart.from_config()
    scenarios = [load_scenario(f, start) for f in files]
    total = len(scenarios) * len(controllers)
    rows: list[dict] = []
    for scenario in scenarios:
        for name, params in controllers.items():
            label = f'[{len(rows) + 1}/{total}] {scenario.name} {name}'

            def show(t: float, label: str = label, end: float = scenario.duration) -> None:
                print(f'\r{label}: sim time {t:5.2f} / {end} s', end='', flush=True)

            run = simulate_scenario(
                scenario, name, params, show, settle_cache=settle_cache, engine=engine
            )
            row = {
                'scenario': scenario.name,
                'controller': name,
                'seed': scenario.seed,
                'expect_fall': scenario.expect_fall,
                'duration': float(run.series.t[-1] + run.series.t0),
                'steps': len(run.series.t),
                'wall_s': round(run.wall, 3),
                'rtf': round(float(run.series.t[-1] + run.series.t0) / run.wall, 3),
                **metrics_row(run, scenario.metric_window),
            }
            rows.append(row)
            fell = f'FELL at {row["fall_t"]:.2f} s' if row['fell'] else 'standing'
            log(
                f'\r{label}: {row["duration"]:.1f} s in {run.wall:.1f} s ({row["rtf"]:.2f}x), '
                f'err x/z {_num(row["err_x_mean"])}/{_num(row["err_z_mean"])} m, jerk '
                f'{_num(row["rms_joint_jerk"])} rad/s^3, pitch {_num(row["peak_pitch_deg"])} '
                f'deg, {fell}'
            )
    write_rows(rows, out)
    return rows


def write_rows(rows: list[dict], out: Path) -> None:
    """``out`` (JSON: ``columns`` with units, ``rows``) and its .csv sibling (one row per run)."""
    out.parent.mkdir(parents=True, exist_ok=True)
    columns = {**RUN_COLUMNS, **COLUMNS}
    clean = [{k: _json_value(row.get(k)) for k in columns} for row in rows]
    out.write_text(json.dumps({'columns': columns, 'rows': clean}, indent=1) + '\n')
    with out.with_suffix('.csv').open('w', newline='') as f:
        writer = csv.DictWriter(f, fieldnames=list(columns))
        writer.writeheader()
        for row in clean:
            writer.writerow({k: '' if v is None else v for k, v in row.items()})


def _num(value: object) -> str:
    return f'{value:.4g}' if isinstance(value, float) else str(value)


def _json_value(value: object) -> object:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description='Run the experiment in-process (no ROS).')
    parser.add_argument('--only', action='append', default=[], help='<condition>_<controller>')
    parser.add_argument('--duration', type=float, help='sim seconds (default: experiment.yaml)')
    parser.add_argument('--experiment', default='config/experiment.yaml')
    parser.add_argument('--out', help='results/batch.json (scenarios: results/scenario_runs.json)')
    parser.add_argument(
        '--momentum-input',
        help='override the fuzzy s-dot signal of config/fuzzy_rules.yaml (e.g. none: held at ZO)',
    )
    parser.add_argument(
        '--scenario',
        nargs='+',
        metavar='FILE|DIR',
        help='run these scenario files (a folder: its *.yaml) with each controller',
    )
    parser.add_argument(
        '--controller',
        action='append',
        default=[],
        help='with --scenario: only this controller of the experiment file (repeatable)',
    )
    parser.add_argument(
        '--engine', choices=ENGINES, help="the sim's physics engine (default: config/sim.yaml's)"
    )
    args = parser.parse_args(argv)
    if args.scenario:
        return _main_scenarios(parser, args)
    overrides: dict = {}
    out = resolve_path(args.out or 'results/batch.json')
    if args.momentum_input:
        ctl = node_parameters('fuzzy_pi_node', NODE_FILES['fuzzy_pi_node'])
        rules = yaml.safe_load(resolve_path(ctl['rules_path']).read_text())
        rules['inputs']['s_dot']['signal'] = args.momentum_input
        out.parent.mkdir(parents=True, exist_ok=True)
        rules_file = out.parent / f'fuzzy_rules_momentum_{args.momentum_input}.yaml'
        rules_file.write_text(yaml.safe_dump(rules, sort_keys=False))
        overrides['rules_path'] = str(rules_file)
    cases, experiment = experiment_cases(args.experiment)
    if args.only:
        unknown = set(args.only) - {c.name for c in cases}
        if unknown:
            parser.error(f'unknown case(s) {sorted(unknown)}; known: {[c.name for c in cases]}')
        cases = [c for c in cases if c.name in args.only]
    duration = float(args.duration or experiment['duration'])
    table: dict = {}
    with SettleCache() as cache, collector_paused():
        for case in cases:
            table.setdefault(case.condition, {})[case.controller] = _run_case(
                case, duration, float(experiment['metric_start']), overrides, cache, args.engine
            )
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(table, indent=2, sort_keys=True) + '\n')
    print(f'batch_run: wrote {out}')
    return 0


def _run_case(
    case: Case,
    duration: float,
    metric_start: float,
    overrides: dict,
    cache: SettleCache,
    engine: str | None = None,
) -> dict[str, float]:
    def show(t: float) -> None:
        print(f'\r[{case.name}] sim time {t:5.2f} / {duration} s', end='', flush=True)

    run = simulate_case(
        case, duration, show, controller_overrides=overrides, settle_cache=cache, engine=engine
    )
    dev = mean_abs_deviation(run.series, metric_start)
    print(
        f'\r[{case.name}] {duration} s in {run.wall:.1f} s ({duration / run.wall:.1f}x real '
        'time): ' + '  '.join(f'{a}={v:.5f} m' for a, v in dev.items())
    )
    return dev


def _main_scenarios(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    from fuzzypi_experiments.scenario import ScenarioError

    _, experiment = experiment_cases(args.experiment)
    controllers = dict(experiment['controllers'])
    if args.controller:
        unknown = set(args.controller) - set(controllers)
        if unknown:
            parser.error(f'unknown controller(s) {sorted(unknown)}; known: {sorted(controllers)}')
        controllers = {c: controllers[c] for c in args.controller}
    if args.duration or args.only or args.momentum_input:
        parser.error('--duration, --only and --momentum-input do not apply to --scenario')
    out = resolve_path(args.out or 'results/scenario_runs.json')
    try:
        files = scenario_files(args.scenario)
        with SettleCache() as cache, collector_paused():
            rows = run_scenarios(files, controllers, out, settle_cache=cache, engine=args.engine)
    except ScenarioError as exc:
        print(f'batch_run: {exc}', file=sys.stderr)
        return 2
    falls = sum(1 for r in rows if r['fell'])
    unexpected = [
        f'{r["scenario"]} {r["controller"]}' for r in rows if r['fell'] != r['expect_fall']
    ]
    print(
        f'batch_run: {len(rows)} runs, {falls} fell, {len(unexpected)} not as their scenario '
        f'expects{": " + ", ".join(unexpected) if unexpected else ""}; wrote {out} and '
        f'{out.with_suffix(".csv")}'
    )
    return 0


if __name__ == '__main__':
    sys.exit(main())
