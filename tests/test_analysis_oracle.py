"""The analysis against an oracle: synthetic bags whose deviations are known, through `analyze`.

Each run's bag holds a desired and a measured end-effector trajectory chosen here, with a
different error per axis and per run, so a wrong metric window, swapped axes, a unit slip or a
run read from the wrong bag all change table2.json. The expected values are computed here
directly from the same formulas, sample by sample, independently of fuzzypi_experiments.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import yaml
from fuzzypi_bag.msgdefs import installed_typestore
from fuzzypi_bag.storage import BagWriter
from fuzzypi_common.stamps import split_ns
from graph import ROOT

PERIOD_NS = 4_000_000
STEPS = 751  # 3 s of 4 ms steps, 0 .. 3.0 s
METRIC_START = 1.3  # s: between two samples is not allowed to matter, on one it must count
CONDITIONS = {'no_mass': 0.0, 'mass': 5.0}
CONTROLLERS = {
    'pi': {'mode': 'pi'},
    'fuzzy_pi': {'mode': 'fuzzy_pi'},
    'fuzzy_pi_error_only': {'mode': 'fuzzy_pi', 'momentum_input': 'none'},
}
TYPES = {
    '/fuzzy_pi/state': 'fuzzypi_msgs/msg/FuzzyPIState',
    '/torso/angular_momentum': 'geometry_msgs/msg/Vector3Stamped',
    '/imu/torso': 'sensor_msgs/msg/Imu',
    '/torso/pose': 'geometry_msgs/msg/PoseStamped',
}


def error(run: int, axis: int, t: np.ndarray) -> np.ndarray:
    """The known tracking error of run ``run`` on ``axis`` [m]: signed, growing after 1 s."""
    scale = 1e-3 * (1 + run) * (1 + 3 * axis)
    return scale * (np.sin(2.0 * t + axis) + 0.5 * np.clip(t - 1.0, 0.0, None))


def desired(axis: int, t: np.ndarray) -> np.ndarray:
    return 0.2 * axis + 0.05 * t * (axis + 1)


def write_run(folder, ts, run: int, controller: str) -> None:
    T = ts.types
    writer = BagWriter(folder)
    channels = {
        topic: writer.add_topic(topic, msgtype, _definition(msgtype))
        for topic, msgtype in TYPES.items()
    }
    t = np.arange(STEPS) * PERIOD_NS * 1e-9
    for k in range(STEPS):
        ns = k * PERIOD_NS
        sec, nanosec = split_ns(ns)
        header = T['std_msgs/msg/Header'](
            stamp=T['builtin_interfaces/msg/Time'](sec=sec, nanosec=nanosec), frame_id='world'
        )
        fuzzy = controller != 'pi'
        axes = []
        for i, name in enumerate('xyz'):
            d = float(desired(i, t[k : k + 1])[0])
            e = float(error(run, i, t[k : k + 1])[0])
            kp = 1.0 + (0.3 * math.sin(t[k]) if fuzzy and i != 1 else 0.0)
            axes.append(
                T['fuzzypi_msgs/msg/FuzzyPIAxis'](
                    name=name, desired=d, measured=d - e, error=e, error_integral=0.0,
                    error_change=0.0, momentum_change=0.0, error_membership=np.zeros(5),
                    momentum_membership=np.array([0.0, 0.0, 1.0, 0.0, 0.0]),
                    rule_strength=np.zeros(25), adaptive=fuzzy and i != 1, kp=kp, ki=0.5,
                    feedforward=0.0, command=0.0, saturated=False,
                )
            )  # fmt: skip
        state = T['fuzzypi_msgs/msg/FuzzyPIState'](
            header=header, mode=1 if fuzzy else 0, set_names=['NL', 'NS', 'ZO', 'PS', 'PL'],
            axes=axes, trajectory_time=float(t[k]), rejected_inputs=0, status=0,
        )  # fmt: skip
        V3, Q = T['geometry_msgs/msg/Vector3'], T['geometry_msgs/msg/Quaternion']
        pitch = 0.01 * math.sin(t[k])
        q = Q(x=0.0, y=math.sin(pitch / 2), z=0.0, w=math.cos(pitch / 2))
        msgs = {
            '/fuzzy_pi/state': state,
            '/torso/angular_momentum': T['geometry_msgs/msg/Vector3Stamped'](
                header=header, vector=V3(x=0.0, y=0.1 * math.sin(t[k]), z=0.0)
            ),
            '/imu/torso': T['sensor_msgs/msg/Imu'](
                header=header,
                orientation=q,
                orientation_covariance=np.zeros(9),
                angular_velocity=V3(x=0.0, y=0.0, z=0.0),
                angular_velocity_covariance=np.zeros(9),
                linear_acceleration=V3(x=0.0, y=0.0, z=9.81),
                linear_acceleration_covariance=np.zeros(9),
            ),
            '/torso/pose': T['geometry_msgs/msg/PoseStamped'](
                header=header,
                pose=T['geometry_msgs/msg/Pose'](
                    position=T['geometry_msgs/msg/Point'](x=0.0, y=0.0, z=1.09), orientation=q
                ),
            ),
        }
        for topic, msg in msgs.items():
            writer.write(channels[topic], ns, ns, bytes(ts.serialize_cdr(msg, TYPES[topic])))
    writer.close()


def _definition(msgtype: str) -> str:
    from fuzzypi_bag.msgdefs import complete_definition

    return complete_definition(msgtype)


def expected_table(metric_start: float) -> dict:
    """Mean |desired - measured| over the samples at or after ``metric_start``, by hand."""
    t = np.arange(STEPS) * PERIOD_NS * 1e-9
    table: dict = {}
    run = 0
    for condition in CONDITIONS:
        for controller in CONTROLLERS:
            window = [k for k in range(STEPS) if t[k] >= metric_start - 1e-9]
            table.setdefault(condition, {})[controller] = {
                axis: sum(abs(float(error(run, i, t[k : k + 1])[0])) for k in window) / len(window)
                for i, axis in enumerate('xyz')
            }
            run += 1
    return table


@pytest.fixture(scope='module')
def analysed(tmp_path_factory):
    base = tmp_path_factory.mktemp('oracle')
    ts = installed_typestore(list(TYPES.values()))
    experiment = yaml.safe_load((ROOT / 'config' / 'experiment.yaml').read_text())
    experiment.update(
        duration=3.0, metric_start=METRIC_START, conditions=CONDITIONS, controllers=CONTROLLERS
    )
    (base / 'experiment.yaml').write_text(yaml.safe_dump(experiment))
    run = 0
    for condition in CONDITIONS:
        for controller in CONTROLLERS:
            write_run(base / 'bags' / f'{condition}_{controller}', ts, run, controller)
            run += 1
    from fuzzypi_experiments.analysis import main as analyze  # the console script, in process

    code = analyze(
        [
            '--bags', str(base / 'bags'), '--out', str(base / 'results'),
            '--experiment', str(base / 'experiment.yaml'), '--engines', 'pybullet',
            '--tuned-runs', 'bags', '--estimated-runs', 'bags',  # synthetic: the paper's alone
        ]
    )  # fmt: skip
    assert code == 0
    return json.loads((base / 'results' / 'table2.json').read_text())


def test_table2_is_the_mean_deviation_from_the_metric_start_per_axis(analysed):
    expected = expected_table(METRIC_START)
    assert analysed['metric_start_s'] == METRIC_START
    ours = analysed['ours']
    assert set(ours) == set(CONDITIONS) and all(set(v) == set(CONTROLLERS) for v in ours.values())
    for condition, per in expected.items():
        for controller, axes in per.items():
            for axis, value in axes.items():
                got = ours[condition][controller][axis]
                assert got == pytest.approx(value, rel=1e-12, abs=1e-15), (
                    condition, controller, axis,
                )  # fmt: skip


def test_the_oracle_tells_a_wrong_window_swapped_axes_and_units_apart(analysed):
    """The expected values are far enough apart that each classic slip would fail the test."""
    right = expected_table(METRIC_START)['mass']['fuzzy_pi']
    shifted = expected_table(METRIC_START + 0.2)['mass']['fuzzy_pi']
    earlier = expected_table(METRIC_START - 0.004)['mass']['fuzzy_pi']  # one sample more
    for axis in 'xyz':
        assert abs(shifted[axis] - right[axis]) > 1e-3 * right[axis]
        assert abs(earlier[axis] - right[axis]) > 1e-6 * right[axis]
    assert len({round(v, 9) for v in right.values()}) == 3  # every axis its own value
    assert max(right.values()) < 0.1  # metres, not millimetres
