"""The torso estimator against the simulator's truth, in one process (no ROS).

One control step here is what the lockstep graph with ``torso_state: estimator`` does with step
k: the world's state k gives what a real driver publishes (joint positions and velocities, the
IMU), ``fuzzypi_control.estimator.EstimatorStep`` (estimator_node's core) makes the torso pose
and momentum from it, and the same ``ControlStep`` as ``batch`` answers on that estimate. The
world's own torso pose and momentum, its ground truth, are kept beside the estimate.

    python -m fuzzypi_experiments.estimation [--only mass_fuzzy_pi] [--duration 10]
        [--gyro-noise 2.7e-3] [--truth-in-loop]

prints, per run, the estimator's accuracy (``metrics.estimator_accuracy``) and Table 2's
deviations. Parameters come from the nodes' YAML files (``params.node_parameters``), the
estimator's from config/estimator.yaml.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pybullet as pb
from fuzzypi_common.stamps import header_ns, period_ns, seconds
from fuzzypi_control.config import controller_step, ik_step, read_urdf, robot_parameters
from fuzzypi_control.control_step import ControlStep
from fuzzypi_control.estimator import estimator_step
from fuzzypi_sim.commands import check_command
from fuzzypi_sim.world import HumanoidWorld, WorldConfig

from fuzzypi_experiments.experiment import Case, experiment_cases
from fuzzypi_experiments.metrics import estimator_accuracy, mean_abs_deviation
from fuzzypi_experiments.params import node_parameters
from fuzzypi_experiments.runs import AnalysisError, RunSeries

ROBOT = 'config/robot.yaml'
POSE, MOMENTUM = '/torso/pose', '/torso/angular_momentum'  # the estimate, in an estimated run
TRUTH_POSE, TRUTH_MOMENTUM = '/truth/torso/pose', '/truth/torso/angular_momentum'
NODE_FILES = {
    'sim_node': (ROBOT, 'config/sim.yaml'),
    'ik_node': (ROBOT, 'config/ik.yaml'),
    'fuzzy_pi_node': (ROBOT, 'config/fuzzy_pi.yaml'),
    'estimator_node': (ROBOT, 'config/estimator.yaml'),
}


@dataclass(frozen=True)
class TorsoComparison:
    """The torso estimate beside the truth at the same steps (world, SI)."""

    truth_position: np.ndarray  # (N, 3) torso origin
    truth_orientation: np.ndarray  # (N, 4) quaternion x, y, z, w
    truth_momentum: np.ndarray  # (N, 3) upper body about the torso origin
    estimate_position: np.ndarray
    estimate_orientation: np.ndarray
    estimate_momentum: np.ndarray

    def accuracy(self) -> dict:
        """``metrics.estimator_accuracy`` of these steps."""
        return estimator_accuracy(
            self.truth_position,
            self.truth_orientation,
            self.truth_momentum,
            self.estimate_position,
            self.estimate_orientation,
            self.estimate_momentum,
        )


@dataclass(frozen=True)
class EstimatedRun:
    """One in-process run with the estimator beside the truth, one row per control step."""

    series: RunSeries  # what the controller did (on the estimate, or on the truth)
    torso: TorsoComparison
    feet_tilt: np.ndarray  # (N,) the larger tilt of the two feet from flat [rad] (truth)


def load_comparison(bag_dir: Path) -> TorsoComparison:
    """The estimate (``/torso/*``) and the truth (``/truth/torso/*``) of an estimated run's bag,
    at the steps that have all four."""
    from fuzzypi_bag.reader import BagReader

    topics = (TRUTH_POSE, TRUTH_MOMENTUM, POSE, MOMENTUM)
    with BagReader(bag_dir) as bag:
        by_topic = [{header_ns(m.msg): m.msg for m in bag.messages(t)} for t in topics]
    stamps = sorted(set.intersection(*(set(d) for d in by_topic)))
    if not stamps:
        raise AnalysisError(f'{bag_dir}: no step with {", ".join(topics)}')
    tp, tm, ep, em = ([d[k] for k in stamps] for d in by_topic)

    def position(msgs) -> np.ndarray:
        return np.array([[m.pose.position.x, m.pose.position.y, m.pose.position.z] for m in msgs])

    def orientation(msgs) -> np.ndarray:
        return np.array([[q.x, q.y, q.z, q.w] for q in (m.pose.orientation for m in msgs)])

    def vector(msgs) -> np.ndarray:
        return np.array([[m.vector.x, m.vector.y, m.vector.z] for m in msgs])

    return TorsoComparison(
        position(tp), orientation(tp), vector(tm), position(ep), orientation(ep), vector(em)
    )


def _feet_tilt(world: HumanoidWorld, feet: list[int]) -> float:
    states = pb.getLinkStates(world.body, feet, physicsClientId=world.client)
    z = [pb.getMatrixFromQuaternion(s[5])[8] for s in states]  # R[2, 2] of each foot
    return float(np.arccos(np.clip(min(z), -1.0, 1.0)))


def run_estimated(
    case: Case, duration: float, *, gyro_noise: float = 0.0, in_loop: bool = True
) -> EstimatedRun:
    """Run ``case`` for ``duration`` sim s with the estimator; the controller uses the estimate
    (``in_loop``, the graph's ``torso_state: estimator``) or the truth. ``gyro_noise``: std of the
    simulated IMU's white gyro noise [rad/s] (sim_node's ``gyro_noise``)."""
    sim = node_parameters(
        'sim_node',
        NODE_FILES['sim_node'],
        {'payload_mass': case.payload_mass, 'gyro_noise': gyro_noise},
    )
    ik = node_parameters('ik_node', NODE_FILES['ik_node'])
    ctl = node_parameters(
        'fuzzy_pi_node',
        NODE_FILES['fuzzy_pi_node'],
        {'mode': case.controller, **dict(case.controller_parameters)},
    )
    est = node_parameters(
        'estimator_node', NODE_FILES['estimator_node'], {'payload_mass': case.payload_mass}
    )
    config = WorldConfig.from_parameters(sim)
    estimator = estimator_step(est, read_urdf(robot_parameters(est)))  # as estimator_node
    control = ControlStep(ik_step(ik), controller_step(ctl))
    step_ns, stop_ns = period_ns(sim['control_period']), period_ns(duration)

    rows: dict[str, list] = {k: [] for k in ('t', 'desired', 'measured', 'command', 'kp', 'ki')}
    rows |= {k: [] for k in ('saturated', 'stamp', 'tp', 'tq', 'th', 'ep', 'eq', 'eh', 'tilt')}
    with HumanoidWorld(config) as world:
        limits = np.asarray(world.velocity_limits, dtype=float)
        feet = [world.link_index[f] for f in estimator.estimator.params.feet]
        state, step = world.state(), 0
        while True:
            stamp = step * step_ns
            estimator.joint_state(
                stamp,
                state.joint_names,
                [float(v) for v in state.positions],
                [float(v) for v in state.velocities],
            )
            e = estimator.imu(
                stamp,
                estimator.imu_frame,
                [float(v) for v in state.torso_orientation],
                [float(v) for v in state.imu_angular_velocity],
            )
            assert e is not None  # both halves of the stamp are in
            pose = (e.position, e.orientation, e.angular_momentum)
            if not in_loop:
                pose = (state.torso_position, state.torso_orientation, state.angular_momentum)
            result = control.step(
                stamp,
                state.joint_names,
                [float(v) for v in state.positions],
                *([float(v) for v in x] for x in pose),
            )
            out = result.output
            rows['t'].append(out.trajectory_time)
            rows['stamp'].append(seconds(stamp))
            for key, field in (('desired', 'desired'), ('measured', 'measured')):
                rows[key].append([getattr(a, field) for a in out.axes])
            for key in ('command', 'kp', 'ki', 'saturated'):
                rows[key].append([getattr(a, key) for a in out.axes])
            rows['tp'].append(state.torso_position)
            rows['tq'].append(state.torso_orientation)
            rows['th'].append(state.angular_momentum)
            rows['ep'].append(e.position)
            rows['eq'].append(e.orientation)
            rows['eh'].append(e.angular_momentum)
            rows['tilt'].append(_feet_tilt(world, feet))
            if stamp >= stop_ns or state.fallen:
                break
            state = world.step(check_command(result.answer.qdot, limits).velocities)
            step += 1
    stamps = np.array(rows['stamp'])
    arrays = {k: np.array(v, dtype=float) for k, v in rows.items() if k != 'saturated'}
    used = arrays['eh'] if in_loop else arrays['th']
    series = RunSeries(
        name=case.name,
        t=arrays['t'],
        desired=arrays['desired'],
        measured=arrays['measured'],
        command=arrays['command'],
        kp=arrays['kp'],
        ki=arrays['ki'],
        saturated=np.array(rows['saturated'], dtype=bool),
        momentum_t=stamps,
        momentum=used,
        pitch_t=stamps,
        pitch=np.zeros(len(stamps)),
        t0=float(stamps[0] - arrays['t'][0]),
        torso_position=arrays['ep'] if in_loop else arrays['tp'],
    )
    torso = TorsoComparison(
        arrays['tp'], arrays['tq'], arrays['th'], arrays['ep'], arrays['eq'], arrays['eh']
    )
    return EstimatedRun(series, torso, arrays['tilt'])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description='The torso estimator against the truth.')
    parser.add_argument('--only', action='append', default=[], help='<condition>_<controller>')
    parser.add_argument('--duration', type=float, help='sim s (default: experiment.yaml)')
    parser.add_argument('--experiment', default='config/experiment.yaml')
    parser.add_argument('--gyro-noise', type=float, default=0.0, help='sim gyro std [rad/s]')
    parser.add_argument(
        '--truth-in-loop', action='store_true', help='the controller on the truth, not the estimate'
    )
    args = parser.parse_args(argv)
    cases, experiment = experiment_cases(args.experiment)
    cases = [c for c in cases if not args.only or c.name in args.only]
    duration = float(args.duration or experiment['duration'])
    print(
        f'gyro noise {args.gyro_noise} rad/s, controller on the '
        f'{"truth" if args.truth_in_loop else "estimate"}, {duration} s'
    )
    for case in cases:
        run = run_estimated(
            case, duration, gyro_noise=args.gyro_noise, in_loop=not args.truth_in_loop
        )
        a = run.torso.accuracy()
        dev = mean_abs_deviation(run.series, float(experiment['metric_start']))
        print(
            f'{case.name:>24}: position max {a["position_max_mm"]:.4f} mm, orientation max '
            f'{a["orientation_max_deg"]:.2e} deg, momentum rms '
            + '/'.join(f'{v:.2f}' for v in a['momentum_rms_percent'])
            + ' % of range (range '
            + '/'.join(f'{v:.3f}' for v in a['momentum_range'])
            + f' N m s), feet tilt max {np.degrees(run.feet_tilt.max()):.3f} deg; Table 2 '
            + ' '.join(f'{k}={v:.5f}' for k, v in dev.items())
        )
    return 0


if __name__ == '__main__':
    sys.exit(main())
