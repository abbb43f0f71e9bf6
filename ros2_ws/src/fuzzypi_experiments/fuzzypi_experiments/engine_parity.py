"""``engine_parity``: the same cases on PyBullet and on MuJoCo, each figure as measured.

    engine_parity [--out results/engine_parity.json] [--docs DIR]

Every case runs on both engines from the same parameters (config/robot.yaml, config/sim.yaml;
only ``engine`` differs), in process, with the very plants and the control step the graph runs:

* standing, after the settle (no payload, and holding the paper's 5 kg tool): torso height,
  centre of pressure, each foot's normal force, each the mean over ``STAND_WINDOW`` of standing
  with the arm still (a snapshot would catch a sway that has not died out: MuJoCo's is less
  damped), and the CoP's peak-to-peak over that window;
* the arm's joint-velocity step response from the settled stance (no payload): a step of
  ``STEP_VELOCITY`` on the shoulder and elbow pitch joints, each joint's velocity after 0.1 s
  and 0.4 s as a fraction of its command;
* the sway's decay after that step stops: torso pitch 0.4 s after the stop, and the peak-to-peak
  pitch in each of the two seconds after it (less damped sway keeps more);
* the paper's 5 kg reach (``mass_fuzzy_pi``, the batch runner): peak and mean torso pitch,
  peak and RMS upper-body momentum H_y, Table 2's deviation;
* config/scenarios/push_reach_5kg.yaml (Fuzzy-PI): the hand's push-caused displacement, its
  distance to the same run without the push, peak and RMS over 2 s from the push
  (:func:`fuzzypi_experiments.push_response.push_deviation`);
* config/scenarios/pickup_5kg.yaml (PI): the 5 kg tool picked up in the reach's pause, over the
  scenario's metric window from the pick-up on: the RMS tracking error, the RMS joint jerk of
  the commands (the servos' damping meets the new inertia) and the peak torso pitch.

The table gives each figure on both engines, their difference (and ratio, where one is a
fraction) and, where the issue set one, the goal: static figures within 2 mm and 5 %, arm
tracking within 1 %; the dynamic figures are reported as they are. Written as JSON (``--out``)
and printed as Markdown; ``--docs DIR`` also writes ``DIR/engine_parity.md`` and ``.json``
stamped like the other generated pages.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Callable, Mapping
from contextlib import closing
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any

import numpy as np
from fuzzypi_sim.config import ENGINES, WorldConfig
from fuzzypi_sim.plants import humanoid_world

from fuzzypi_experiments.batch import NODE_FILES, collector_paused, metrics_row, simulate_case
from fuzzypi_experiments.batch import simulate_scenario as scenario_run
from fuzzypi_experiments.experiment import experiment_cases
from fuzzypi_experiments.paper_metrics import mean_abs_deviation
from fuzzypi_experiments.params import node_parameters, resolve_path
from fuzzypi_experiments.parity_figures import Figure, as_json, goals_sentence, markdown
from fuzzypi_experiments.push_response import push_deviation
from fuzzypi_experiments.results_pages import Stamp, make_stamp
from fuzzypi_experiments.scenario import load_scenario

STEP_VELOCITY = 0.5  # [rad/s] the step on each stepped joint
STEPPED = {'r_shoulder_pitch': -1.0, 'r_elbow_pitch': 1.0}  # joint -> sign of its step
STEP_TIME = 0.4  # [s] the step lasts this long, then the arm stops
AFTER_STOP = 2.0  # [s] of sway watched after the stop
REACH_CASE = 'mass_fuzzy_pi'
PUSH_SCENARIO = 'config/scenarios/push_reach_5kg.yaml'
PUSH_CONTROLLER = 'fuzzy_pi'
PUSH_WINDOW = 2.0  # [s] from the push's start
PICKUP_SCENARIO = 'config/scenarios/pickup_5kg.yaml'
PICKUP_CONTROLLER = 'pi'
STAND_WINDOW = 2.0  # [s] of standing with the arm still after the settle, averaged
STATIC_MM, STATIC_RATIO, TRACKING_RATIO = 2.0, 0.05, 0.01  # the goals


def sim_parameters(engine: str, **overrides: Any) -> dict[str, Any]:
    return node_parameters('sim_node', NODE_FILES['sim_node'], {'engine': engine, **overrides})


def standing(engine: str, payload: float) -> dict[str, float]:
    """The settled stance's figures, each averaged over ``STAND_WINDOW`` with the arm still."""
    config = WorldConfig.from_parameters(sim_parameters(engine, payload_mass=payload))
    still = np.zeros(len(config.arm_joints))
    with closing(humanoid_world(config)) as world:
        states = [world.step(still) for _ in range(round(STAND_WINDOW / config.control_period))]
    if any(s.cop is None or s.foot_forces is None for s in states):
        raise ValueError(f'the {engine} plant reports no centre of pressure or foot forces')
    height = np.array([s.torso_position[2] for s in states])
    cop = np.array([s.cop for s in states])
    forces = np.array([s.foot_forces for s in states])
    return {
        'torso height': 1e3 * float(height.mean()),
        'CoP x': 1e3 * float(cop[:, 0].mean()),
        'CoP y': 1e3 * float(cop[:, 1].mean()),
        'left foot force': float(forces[:, 0].mean()),
        'right foot force': float(forces[:, 1].mean()),
        'CoP x peak-to-peak': 1e3 * float(np.ptp(cop[:, 0])),
    }


def step_and_sway(engine: str) -> dict[str, float]:
    """The arm's velocity step from the settled stance, then the sway after it stops."""
    config = WorldConfig.from_parameters(sim_parameters(engine))
    period = config.control_period
    with closing(humanoid_world(config)) as world:
        arm = list(config.arm_joints)
        index = [world.joint_names.index(n) for n in arm]
        command = np.zeros(len(arm))
        for name, sign in STEPPED.items():
            command[arm.index(name)] = sign * STEP_VELOCITY
        out: dict[str, float] = {}
        for k in range(1, round(STEP_TIME / period) + 1):
            s = world.step(command)
            for at in (0.1, STEP_TIME):
                if k == round(at / period):
                    for name, sign in STEPPED.items():
                        v = s.velocities[index[arm.index(name)]]
                        out[f'{name} at {at:g} s'] = float(v / (sign * STEP_VELOCITY))
        pitch = []
        for _ in range(round(AFTER_STOP / period)):
            pitch.append(math.degrees(world.step(np.zeros(len(arm))).torso_pitch))
    p = np.array(pitch)
    second = round(1.0 / period)
    out['pitch 0.4 s after the stop'] = float(p[round(0.4 / period) - 1])
    out['pitch peak-to-peak, 1st s after'] = float(np.ptp(p[:second]))
    out['pitch peak-to-peak, 2nd s after'] = float(np.ptp(p[second : 2 * second]))
    return out


def reach(engine: str) -> dict[str, float]:
    cases, experiment = experiment_cases()
    case = next(c for c in cases if c.name == REACH_CASE)
    run = simulate_case(case, float(experiment['duration']), engine=engine)
    series = run.series
    pitch = np.degrees(series.pitch)
    h_y = series.momentum[:, 1]
    start = float(experiment['metric_start'])
    window = series.t >= start
    dev = mean_abs_deviation(series, start)
    return {
        'peak torso pitch': float(pitch.max()),
        'mean torso pitch, metric window': float(pitch[window].mean()),
        'peak abs(H_y)': float(np.abs(h_y).max()),
        'RMS H_y': float(np.sqrt(np.mean(h_y**2))),
        'Table 2 X deviation': 1e3 * dev['x'],
        'Table 2 Z deviation': 1e3 * dev['z'],
    }


def push(engine: str) -> dict[str, float]:
    scenario = load_scenario(resolve_path(PUSH_SCENARIO))
    calm = replace(scenario, sim={**scenario.sim, 'push_force': 0.0})
    params = experiment_cases()[1]['controllers'][PUSH_CONTROLLER]
    runs = [scenario_run(s, PUSH_CONTROLLER, params, engine=engine) for s in (scenario, calm)]
    start = float(scenario.sim['push_start'])
    t = runs[0].plant.stamps
    pushed_ee, calm_ee = (r.plant.ee_position for r in runs)
    if pushed_ee is None or calm_ee is None:
        raise ValueError(f'the {engine} plant reports no hand position')
    deviation = push_deviation(pushed_ee, calm_ee, t, (start, start + PUSH_WINDOW))
    return {
        'hand displacement, peak': 1e3 * deviation.peak,
        'hand displacement, RMS': 1e3 * deviation.rms,
    }


def pickup(engine: str) -> dict[str, float]:
    scenario = load_scenario(resolve_path(PICKUP_SCENARIO))
    params = experiment_cases()[1]['controllers'][PICKUP_CONTROLLER]
    run = scenario_run(scenario, PICKUP_CONTROLLER, params, engine=engine)
    metrics = metrics_row(run, scenario.metric_window)
    x, z, jerk, pitch = (
        float(metrics[k])  # type: ignore[arg-type]  # the row's numbers
        for k in ('err_x_rms', 'err_z_rms', 'rms_joint_jerk', 'peak_pitch_deg')
    )
    return {
        'RMS error X': 1e3 * x,
        'RMS error Z': 1e3 * z,
        'RMS joint jerk of the commands': jerk,
        'peak torso pitch': pitch,
    }


# (case, function of the engine, {figure: (unit, goal, limit)})
CASES: list[tuple[str, Callable[[str], Mapping[str, float]], dict[str, tuple[str, str, float]]]] = [
    (
        'standing, no payload',
        lambda e: standing(e, 0.0),
        {
            'torso height': ('mm', 'abs', STATIC_MM),
            'CoP x': ('mm', 'abs', STATIC_MM),
            'CoP y': ('mm', 'abs', STATIC_MM),
            'left foot force': ('N', 'rel', STATIC_RATIO),
            'right foot force': ('N', 'rel', STATIC_RATIO),
            'CoP x peak-to-peak': ('mm', '', 0.0),  # the sway left: reported as it is
        },
    ),
    (
        'standing, 5 kg tool',
        lambda e: standing(e, 5.0),
        {
            'torso height': ('mm', 'abs', STATIC_MM),
            'CoP x': ('mm', 'abs', STATIC_MM),
            'CoP y': ('mm', 'abs', STATIC_MM),
            'left foot force': ('N', 'rel', STATIC_RATIO),
            'right foot force': ('N', 'rel', STATIC_RATIO),
            'CoP x peak-to-peak': ('mm', '', 0.0),  # the sway left: reported as it is
        },
    ),
    (
        'arm velocity step, then stop',
        step_and_sway,
        {
            **{
                f'{n} at {at:g} s': ('of command', 'rel', TRACKING_RATIO)
                for n in STEPPED
                for at in (0.1, STEP_TIME)
            },
            'pitch 0.4 s after the stop': ('deg', '', 0.0),
            'pitch peak-to-peak, 1st s after': ('deg', '', 0.0),
            'pitch peak-to-peak, 2nd s after': ('deg', '', 0.0),
        },
    ),
    (
        "paper's 5 kg reach (Fuzzy-PI)",
        reach,
        {
            'peak torso pitch': ('deg', '', 0.0),
            'mean torso pitch, metric window': ('deg', '', 0.0),
            'peak abs(H_y)': ('N m s', '', 0.0),
            'RMS H_y': ('N m s', '', 0.0),
            'Table 2 X deviation': ('mm', '', 0.0),
            'Table 2 Z deviation': ('mm', '', 0.0),
        },
    ),
    (
        'push_reach_5kg (Fuzzy-PI)',
        push,
        {
            'hand displacement, peak': ('mm', '', 0.0),
            'hand displacement, RMS': ('mm', '', 0.0),
        },
    ),
    (
        'pickup_5kg (PI)',
        pickup,
        {
            'RMS error X': ('mm', '', 0.0),
            'RMS error Z': ('mm', '', 0.0),
            'RMS joint jerk of the commands': ('rad/s^3', '', 0.0),
            'peak torso pitch': ('deg', '', 0.0),
        },
    ),
]


def measure(log: Callable[[str], None] = print) -> list[Figure]:
    """Every case on every engine: the figures."""
    figures = []
    for case, run, spec in CASES:
        values = {}
        for engine in ENGINES:
            log(f'engine_parity: {case} on {engine}')
            values[engine] = dict(run(engine))
        for name, (unit, goal, limit) in spec.items():
            by_engine = {e: values[e][name] for e in ENGINES}
            figures.append(Figure(case, name, unit, by_engine, goal, limit))
    return figures


def page(figures: list[Figure], stamp: Stamp) -> str:
    return '\n'.join(
        [
            '# Engine parity: the humanoid on PyBullet and on MuJoCo',
            '',
            stamp.line('engine_parity') + '.',
            '',
            'The same cases from the same parameters on both engines (`engine_parity`; what each '
            f'case is: `fuzzypi_experiments.engine_parity`). {goals_sentence(figures)}',
            '',
            *markdown(figures),
            '',
        ]
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog='engine_parity', description='The same cases on PyBullet and MuJoCo, side by side.'
    )
    parser.add_argument('--out', default='results/engine_parity.json', help='the JSON figures')
    parser.add_argument('--docs', type=Path, help='also write DIR/engine_parity.md and .json')
    args = parser.parse_args(argv)
    with collector_paused():
        figures = measure()
    out = resolve_path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    clean = as_json(figures)
    out.write_text(json.dumps({'figures': clean}, indent=1) + '\n')
    print('\n'.join(markdown(figures)))
    print(f'engine_parity: wrote {out}')
    if args.docs is not None:
        written = write_pages(figures, args.docs.resolve())
        print(f'engine_parity: wrote {written} and engine_parity.json')
    return 0


def write_pages(figures: list[Figure], docs: Path) -> Path:
    """``docs/engine_parity.md`` and ``.json`` (the figures and the stamp): the page."""
    docs.mkdir(parents=True, exist_ok=True)
    stamp = make_stamp(resolve_path('.'))
    (docs / 'engine_parity.md').write_text(page(figures, stamp))
    data = {'figures': as_json(figures), 'stamp': asdict(stamp)}
    (docs / 'engine_parity.json').write_text(json.dumps(data, indent=1) + '\n')
    return docs / 'engine_parity.md'


if __name__ == '__main__':
    sys.exit(main())
