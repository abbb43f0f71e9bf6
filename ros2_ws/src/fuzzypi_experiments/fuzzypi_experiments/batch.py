"""The experiment in one process: the same core classes as the graph, no ROS in between.

One control step k here is exactly what the lockstep graph does with step k: the world's state k
(``HumanoidWorld.state()``), stamped ``k * control_period`` in integer ns, goes through
``fuzzypi_control.control_step.ControlStep`` - the very ``IKStep`` and ``ControllerStep`` that
``ik_node`` and ``fuzzy_pi_node`` run, with the values their messages would carry - and its joint
velocities through what ``sim_node`` does with ``/arm_controller/commands`` (``check_command``,
then ``HumanoidWorld.step``).

Every value crosses the graph as an IEEE double (CDR float64), so a lockstep graph run and a
batch run of the same case give identical numbers; the parameters come from the same YAML files
through ``params.node_parameters``. The run ends as the
graph's does: the sim stops after ``duration`` and the controller answers that last state too.

    batch_run [--only no_mass_pi] [--duration 10] [--out results/batch.json]
              [--momentum-input none]   # an ablation: the fuzzy s-dot input held at ZO
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable

import numpy as np
import yaml
from fuzzypi_common.stamps import period_ns as stamps_period_ns
from fuzzypi_common.stamps import seconds
from fuzzypi_control.config import controller_step, ik_step
from fuzzypi_control.control_step import ControlStep
from fuzzypi_sim.commands import check_command
from fuzzypi_sim.world import HumanoidWorld, WorldConfig

from fuzzypi_experiments.metrics import mean_abs_deviation
from fuzzypi_experiments.runs import RunSeries
from fuzzypi_experiments.experiment import Case, experiment_cases
from fuzzypi_experiments.params import node_parameters, resolve_path

ROBOT = 'config/robot.yaml'
ROW_FIELDS = (
    't',
    'desired',
    'measured',
    'command',
    'kp',
    'ki',
    'saturated',
    'stamp',
    'momentum',
    'pitch',
)
NODE_FILES = {
    'sim_node': (ROBOT, 'config/sim.yaml'),
    'ik_node': (ROBOT, 'config/ik.yaml'),
    'fuzzy_pi_node': (ROBOT, 'config/fuzzy_pi.yaml'),
}


def run_case(
    case: Case,
    duration: float,
    progress: Callable[[float], None] | None = None,
    *,
    controller_overrides: dict | None = None,
) -> RunSeries:
    """Run one case for ``duration`` sim seconds; one row per control step, as the bag has.

    ``controller_overrides`` replace fuzzy_pi_node parameters (e.g. another ``rules_path``).
    """
    sim = node_parameters('sim_node', NODE_FILES['sim_node'], {'payload_mass': case.payload_mass})
    ik = node_parameters('ik_node', NODE_FILES['ik_node'])
    ctl = node_parameters(
        'fuzzy_pi_node',
        NODE_FILES['fuzzy_pi_node'],
        {
            'mode': case.controller,
            **dict(case.controller_parameters),
            **(controller_overrides or {}),
        },
    )

    control = ControlStep(ik_step(ik), controller_step(ctl))
    period_ns = stamps_period_ns(sim['control_period'])
    stop_ns = stamps_period_ns(duration)

    rows: dict[str, list] = {k: [] for k in ROW_FIELDS}
    with HumanoidWorld(WorldConfig.from_parameters(sim)) as world:
        limits = np.asarray(world.velocity_limits, dtype=float)
        state = world.state()
        step = 0
        while True:
            stamp_ns = step * period_ns
            h = [float(v) for v in state.angular_momentum]
            result = control.step(
                stamp_ns,
                state.joint_names,
                [float(v) for v in state.positions],
                [float(v) for v in state.torso_position],
                [float(v) for v in state.torso_orientation],
                h,
            )
            out = result.output
            rows['t'].append(out.trajectory_time)
            rows['stamp'].append(seconds(stamp_ns))
            rows['desired'].append([a.desired for a in out.axes])
            rows['measured'].append([a.measured for a in out.axes])
            rows['command'].append([a.command for a in out.axes])
            rows['kp'].append([a.kp for a in out.axes])
            rows['ki'].append([a.ki for a in out.axes])
            rows['saturated'].append([a.saturated for a in out.axes])
            rows['momentum'].append(h)
            rows['pitch'].append(state.torso_pitch)
            if stamp_ns >= stop_ns or state.fallen:
                break
            check = check_command(result.answer.qdot, limits)
            state = world.step(check.velocities)
            step += 1
            if progress is not None and step % 250 == 0:
                progress(seconds(step * period_ns))
    stamps = np.array(rows['stamp'])
    return RunSeries(
        name=case.name,
        t=np.array(rows['t'], dtype=float),
        desired=np.array(rows['desired'], dtype=float),
        measured=np.array(rows['measured'], dtype=float),
        command=np.array(rows['command'], dtype=float),
        kp=np.array(rows['kp'], dtype=float),
        ki=np.array(rows['ki'], dtype=float),
        saturated=np.array(rows['saturated'], dtype=bool),
        momentum_t=stamps,
        momentum=np.array(rows['momentum'], dtype=float),
        pitch_t=stamps,
        pitch=np.array(rows['pitch'], dtype=float),
        t0=float(stamps[0] - rows['t'][0]),
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description='Run the experiment in-process (no ROS).')
    parser.add_argument('--only', action='append', default=[], help='<condition>_<controller>')
    parser.add_argument('--duration', type=float, help='sim seconds (default: experiment.yaml)')
    parser.add_argument('--experiment', default='config/experiment.yaml')
    parser.add_argument('--out', default='results/batch.json', help='deviation table (JSON)')
    parser.add_argument(
        '--momentum-input',
        help='override the fuzzy s-dot signal of config/fuzzy_rules.yaml (e.g. none: held at ZO)',
    )
    args = parser.parse_args(argv)
    overrides: dict = {}
    if args.momentum_input:
        ctl = node_parameters('fuzzy_pi_node', NODE_FILES['fuzzy_pi_node'])
        rules = yaml.safe_load(resolve_path(ctl['rules_path']).read_text())
        rules['inputs']['s_dot']['signal'] = args.momentum_input
        out_dir = resolve_path(args.out).parent
        out_dir.mkdir(parents=True, exist_ok=True)
        rules_file = out_dir / f'fuzzy_rules_momentum_{args.momentum_input}.yaml'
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
    for case in cases:
        start = time.monotonic()

        def show(t: float, name: str = case.name) -> None:
            print(f'\r[{name}] sim time {t:5.2f} / {duration} s', end='', flush=True)

        series = run_case(case, duration, show, controller_overrides=overrides)
        wall = time.monotonic() - start
        dev = mean_abs_deviation(series, float(experiment['metric_start']))
        table.setdefault(case.condition, {})[case.controller] = dev
        print(
            f'\r[{case.name}] {duration} s in {wall:.1f} s ({duration / wall:.1f}x real time): '
            + '  '.join(f'{a}={v:.5f} m' for a, v in dev.items())
        )
    out = resolve_path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(table, indent=2, sort_keys=True) + '\n')
    print(f'batch_run: wrote {out}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
