"""PI and Fuzzy-PI end-effector controllers (eqs. 8-15): behaviour of the ROS-free core."""

from __future__ import annotations

import math
import random
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import yaml
from fuzzypi_control.config import config_from_parameters
from fuzzypi_control.controllers import AntiWindup, EndEffectorController, Mode, Status
from fuzzypi_control.errors import ControllerConfigError
from fuzzypi_control.fuzzy import scheduler_from_dict
from fuzzypi_experiments.params import node_parameters

ROOT = Path(__file__).resolve().parents[1]
START = (0.25, -0.27, 0.70)
DT = 0.004


def params(**overrides) -> dict:
    p = node_parameters('fuzzy_pi_node', [ROOT / 'config' / 'fuzzy_pi.yaml'])
    p['rules_path'] = str(ROOT / 'config' / 'fuzzy_rules.yaml')
    p['trajectory_path'] = str(ROOT / 'config' / 'trajectory.yaml')
    p.update(overrides)
    return p


def controller(**overrides) -> EndEffectorController:
    return EndEffectorController(config_from_parameters(params(**overrides)))


def closed_loop(ctrl, steps=2500, momentum=lambda k: (0.0, 0.0, 0.0), lag=1.0, seed=3):
    """A crude plant: the hand moves by lag * command * dt plus small noise. Returns outputs."""
    rng = random.Random(seed)
    x = list(START)
    outs = []
    for k in range(steps):
        out = ctrl.update(k * DT, x, momentum(k))
        outs.append(out)
        x = [
            xi + lag * vi * DT + rng.gauss(0.0, 1e-5)
            for xi, vi in zip(x, out.velocity, strict=True)
        ]
    return outs


def test_trajectory_starts_at_the_first_measured_position():
    ctrl = controller()
    out = ctrl.update(12.0, START, (0.0, 0.0, 0.0))
    assert out.status is Status.OK
    assert out.desired == START
    assert out.trajectory_time == 0.0
    assert np.array_equal(out.velocity, np.zeros(3))
    out = ctrl.update(12.0 + 7.0, START, (0.0, 0.0, 0.0))  # 7 s into the reach
    assert out.trajectory_time == pytest.approx(7.0)
    offset, _ = ctrl.config.trajectory.sample(7.0)
    assert out.desired == pytest.approx([s + o for s, o in zip(START, offset, strict=True)])


def test_pi_mode_equals_a_hand_computed_discrete_pi_on_a_recorded_sequence():
    """Eq. (8): u = Kp e + Ki sum(e dt), dt from uneven stamps, no limits, no anti-windup."""
    rng = random.Random(7)
    stamps, t = [], 3.0
    for _ in range(800):
        stamps.append(t)
        t += rng.choice((0.004, 0.004, 0.008, 0.002))
    positions = [[s + rng.uniform(-0.05, 0.05) for s in START] for _ in stamps]
    positions[0] = list(START)
    ctrl = controller(mode='pi', speed_limit=0.0, anti_windup='none')
    kp, ki = (1.0, 1.0, 1.0), (1.0, 0.3, 0.5)
    traj = ctrl.config.trajectory
    integral = [0.0, 0.0, 0.0]
    prev = None
    for stamp, pos in zip(stamps, positions, strict=True):
        out = ctrl.update(stamp, pos, (rng.uniform(-5, 5), rng.uniform(-5, 5), 0.0))
        dt = 0.0 if prev is None else stamp - prev
        prev = stamp
        offset, _ = traj.sample(stamp - stamps[0])
        for i in range(3):
            e = START[i] + offset[i] - pos[i]
            integral[i] += e * dt
            assert out.velocity[i] == pytest.approx(kp[i] * e + ki[i] * integral[i], abs=1e-12)
            assert out.axes[i].error_integral == pytest.approx(integral[i], abs=1e-12)
            assert not out.axes[i].adaptive


def test_fuzzy_pi_equals_pi_with_zero_momentum_and_centred_fuzzy_output():
    """Every firing rule gives ZO (= the fixed gains): |s| within NS..PS, s-dot = 0."""
    rng = random.Random(11)
    pi, fz = controller(mode='pi'), controller(mode='fuzzy_pi')
    traj = pi.config.trajectory
    for k in range(2500):
        offset, _ = traj.sample(k * DT)
        # Measured = desired + an error inside the ZO-output region of Table 1's ZO row.
        pos = [
            START[0] + offset[0] + rng.uniform(-0.0099, 0.0099),  # X: NS..PS peaks +-0.01
            START[1] + offset[1] + rng.uniform(-0.2, 0.2),
            START[2] + offset[2] + rng.uniform(-0.0299, 0.0299),  # Z: +-0.03
        ]
        if k == 0:
            pos = list(START)
        a, b = pi.update(k * DT, pos, (0.0, 0.0, 0.0)), fz.update(k * DT, pos, (0.0, 0.0, 0.0))
        assert np.abs(a.velocity - b.velocity).max() <= 1e-15
        assert (b.axes[0].kp, b.axes[0].ki, b.axes[2].kp, b.axes[2].ki) == (1.0, 1.0, 1.0, 0.5)
        assert b.axes[0].adaptive and not b.axes[1].adaptive and b.axes[2].adaptive


def test_fuzzy_pi_equals_pi_for_any_input_when_all_singletons_are_the_fixed_gains(tmp_path):
    rules = yaml.safe_load((ROOT / 'config' / 'fuzzy_rules.yaml').read_text())
    rules['outputs'] = {'kp_x': [1.0] * 5, 'ki_x': [1.0] * 5, 'kp_z': [1.0] * 5, 'ki_z': [0.5] * 5}
    path = tmp_path / 'flat_rules.yaml'
    path.write_text(yaml.safe_dump(rules))
    wobble = lambda k: (0.0, 0.01 * math.sin(0.05 * k), 0.0)  # noqa: E731
    a = closed_loop(controller(mode='pi'), momentum=wobble, lag=0.6)
    b = closed_loop(controller(mode='fuzzy_pi', rules_path=str(path)), momentum=wobble, lag=0.6)
    assert max(np.abs(p.velocity - q.velocity).max() for p, q in zip(a, b, strict=True)) <= 1e-12


def test_fuzzy_pi_reacts_to_the_torso_momentum_about_y_only():
    wobble = lambda k: (0.0, 0.01 * math.sin(0.05 * k), 0.0)  # noqa: E731
    other_axes = lambda k: (5.0 * math.sin(0.05 * k), 0.0, -3.0 * k)  # noqa: E731
    calm = closed_loop(controller(mode='fuzzy_pi'), steps=600)
    pitched = closed_loop(controller(mode='fuzzy_pi'), steps=600, momentum=wobble)
    rolled = closed_loop(controller(mode='fuzzy_pi'), steps=600, momentum=other_axes)
    diff = max(abs(p.axes[0].kp - q.axes[0].kp) for p, q in zip(calm, pitched, strict=True))
    assert diff > 0.1
    assert all(np.array_equal(p.velocity, q.velocity) for p, q in zip(calm, rolled, strict=True))
    # s_dot = eq. (15)'s per-step change through the configured first-order low-pass.
    tau = controller().config.momentum_filter_tau
    assert tau > 0.0
    y = 0.0
    for k in range(1, 11):
        dh = 0.01 * (math.sin(0.05 * k) - math.sin(0.05 * (k - 1)))
        y += DT / (tau + DT) * (dh - y)
    assert pitched[10].axes[0].momentum_change == pytest.approx(y, rel=1e-12)
    assert pitched[10].axes[2].momentum_change == pitched[10].axes[0].momentum_change


def test_unfiltered_s_dot_is_the_per_step_momentum_change(tmp_path):
    rules = yaml.safe_load((ROOT / 'config' / 'fuzzy_rules.yaml').read_text())
    rules['inputs']['s_dot']['filter_time_constant'] = 0.0
    path = tmp_path / 'raw.yaml'
    path.write_text(yaml.safe_dump(rules))
    wobble = lambda k: (0.0, 0.01 * math.sin(0.05 * k), 0.0)  # noqa: E731
    outs = closed_loop(controller(rules_path=str(path)), steps=20, momentum=wobble)
    assert outs[0].axes[0].momentum_change == 0.0
    for k in range(1, 20):
        dh = 0.01 * math.sin(0.05 * k) - 0.01 * math.sin(0.05 * (k - 1))
        assert outs[k].axes[0].momentum_change == pytest.approx(dh, rel=1e-12)


def test_momentum_input_none_schedules_on_the_error_alone(tmp_path):
    rules = yaml.safe_load((ROOT / 'config' / 'fuzzy_rules.yaml').read_text())
    rules['inputs']['s_dot']['signal'] = 'none'
    path = tmp_path / 'none.yaml'
    path.write_text(yaml.safe_dump(rules))
    wobble = lambda k: (0.0, 0.01 * math.sin(0.05 * k), 0.0)  # noqa: E731
    ablated = closed_loop(controller(rules_path=str(path)), steps=600, momentum=wobble)
    calm = closed_loop(controller(), steps=600)  # momentum input 0 all along
    assert all(o.axes[0].momentum_change == 0.0 for o in ablated)
    assert all(np.array_equal(p.velocity, q.velocity) for p, q in zip(ablated, calm, strict=True))
    pitched = closed_loop(controller(), steps=600, momentum=wobble)
    assert any(
        not np.array_equal(p.velocity, q.velocity) for p, q in zip(ablated, pitched, strict=True)
    )


def test_scheduled_gains_stay_in_range_and_match_the_engine():
    sched = scheduler_from_dict(yaml.safe_load((ROOT / 'config' / 'fuzzy_rules.yaml').read_text()))
    wobble = lambda k: (0.0, 0.004 * math.sin(0.03 * k), 0.0)  # noqa: E731
    outs = closed_loop(controller(mode='fuzzy_pi'), momentum=wobble, lag=0.5)
    for out in outs[1:]:
        x, z = out.axes[0], out.axes[2]
        assert 0.5 <= x.kp <= 2.0 and 0.5 <= x.ki <= 2.0 and 0.25 <= z.ki <= 1.0
        s_dot = x.momentum_change
        assert (x.kp, x.ki, z.kp, z.ki) == sched.gains(x.error, z.error, s_dot)
        assert math.isclose(sum(x.rule_strength) > 0, True)
        assert sum(x.error_membership) == pytest.approx(1.0)
    assert len({round(o.axes[2].kp, 6) for o in outs}) > 10  # the gains really move


def jittered_inputs(seed: int, steps: int):
    """(step, hand position, torso momentum) of ``steps`` steps: the hand jitters by up to 5 cm
    about START, the momentum's Y by up to 3e-3 N m s (seeded)."""
    rng = random.Random(seed)
    for k in range(steps):
        pos = [s + rng.uniform(-0.05, 0.05) for s in START]
        yield k, pos, (0.0, rng.uniform(-0.003, 0.003), 0.0)


def test_equal_stamp_is_recomputed_idempotently():
    a, b = controller(), controller()
    for k, pos, h in jittered_inputs(5, 300):
        out_a = a.update(k * DT, pos, h)
        out_b = b.update(k * DT, pos, h)
        again = b.update(k * DT, pos, h)
        assert again.status is Status.RECOMPUTED
        assert np.array_equal(again.velocity, out_b.velocity)
        assert again.axes == out_b.axes
        assert np.array_equal(out_a.velocity, out_b.velocity)


def test_older_stamp_and_nan_are_rejected_counted_and_leave_the_state_alone():
    a, b = controller(), controller()
    for k, pos, h in jittered_inputs(9, 200):
        ref = a.update(k * DT, pos, h)
        if k % 10 == 5:
            old = b.update((k - 3) * DT, pos, h)
            assert old.status is Status.REJECTED_OLD
            assert np.array_equal(old.velocity, np.zeros(3))
            bad = b.update(k * DT, [pos[0], math.nan, pos[2]], h)
            assert bad.status is Status.REJECTED_NONFINITE and not bad.accepted
            assert np.array_equal(bad.velocity, np.zeros(3))
            assert b.update(k * DT, pos, (0.0, math.inf, 0.0)).velocity.tolist() == [0, 0, 0]
        out = b.update(k * DT, pos, h)
        assert np.array_equal(out.velocity, ref.velocity)
    assert b.rejected == 3 * 20 and out.rejected == 60 and a.rejected == 0
    with pytest.raises(ValueError, match='ee_position_world: expected 3'):
        b.update(1.0, [0.0, 0.0], (0.0, 0.0, 0.0))


def test_first_input_nan_publishes_zero_and_does_not_start_the_trajectory():
    ctrl = controller()
    out = ctrl.update(0.0, [math.nan, 0.0, 0.0], (0.0, 0.0, 0.0))
    assert out.status is Status.REJECTED_NONFINITE and not ctrl.started
    assert ctrl.update(0.004, START, (0.0, 0.0, 0.0)).desired == START


def test_speed_limit_keeps_direction_and_flags_saturation():
    ctrl = controller(mode='pi', speed_limit=0.05, anti_windup='none')
    ctrl.update(0.0, START, (0.0, 0.0, 0.0))
    far = [START[0] - 0.3, START[1] + 0.1, START[2] - 0.2]
    out = ctrl.update(DT, far, (0.0, 0.0, 0.0))
    v = out.velocity
    assert np.linalg.norm(v) == pytest.approx(0.05)
    e = np.array([a.error for a in out.axes])
    raw = np.array([1.0, 1.0, 1.0]) * e + np.array([1.0, 0.3, 0.5]) * e * DT
    assert v / np.linalg.norm(v) == pytest.approx(raw / np.linalg.norm(raw))
    assert all(a.saturated for a in out.axes)
    small = controller(mode='pi', speed_limit=0.05)
    small.update(0.0, START, (0.0, 0.0, 0.0))
    assert not any(a.saturated for a in small.update(DT, START, (0.0, 0.0, 0.0)).axes)


@pytest.mark.parametrize('strategy', ['none', 'clamping', 'back_calculation'])
def test_anti_windup_strategies_under_a_stuck_arm(strategy):
    """The arm cannot move (lag 0): the limit clips all the time; the integral must not run away."""
    ctrl = controller(mode='pi', speed_limit=0.02, anti_windup=strategy)
    outs = closed_loop(ctrl, steps=2500, lag=0.0)
    integral_x = outs[-1].axes[0].error_integral
    error_x = outs[-1].axes[0].error
    assert error_x > 0.08  # the target ran away from the stuck hand
    if strategy == 'none':
        assert integral_x > 0.3
    elif strategy == 'clamping':
        # Integrates only until the command first reaches the limit, then holds.
        assert 0.0 < integral_x < 0.01
        held = [o.axes[0].error_integral for o in outs[-500:]]
        assert max(held) - min(held) < 1e-4
    else:
        assert 0.0 < integral_x < 0.1
    assert all(np.linalg.norm(o.velocity) <= 0.02 + 1e-12 for o in outs)


def test_clamping_and_back_calculation_leave_an_unsaturated_run_untouched():
    runs = [
        closed_loop(controller(mode='pi', anti_windup=s), steps=1500)
        for s in ('none', 'clamping', 'back_calculation')
    ]
    for other in runs[1:]:
        assert all(
            np.array_equal(p.velocity, q.velocity) for p, q in zip(runs[0], other, strict=True)
        )


def test_integral_limit_bounds_the_integral():
    outs = closed_loop(
        controller(mode='pi', speed_limit=0.0, anti_windup='none', integral_limit=0.05),
        steps=1500,
        lag=0.0,
    )
    assert max(abs(a.error_integral) for o in outs for a in o.axes) == pytest.approx(0.05)


def test_feedforward_adds_the_desired_velocity():
    ctrl = controller(mode='pi', feedforward=True)
    traj = ctrl.config.trajectory
    for k in range(2000):
        offset, vel = traj.sample(k * DT)
        pos = [s + o for s, o in zip(START, offset, strict=True)]  # perfect tracking
        out = ctrl.update(k * DT, pos, (0.0, 0.0, 0.0))
        assert out.velocity == pytest.approx(vel, abs=1e-12)
        assert [a.feedforward for a in out.axes] == pytest.approx(vel)
    assert max(abs(v) for v in traj.sample(7.5)[1]) > 0.05


def test_feedforward_off_is_the_paper_and_lags_more():
    lagging = closed_loop(controller(mode='pi'), steps=2500)
    ff = closed_loop(controller(mode='pi', feedforward=True), steps=2500)
    err = lambda outs: np.mean([abs(o.axes[2].error) for o in outs[1500:]])  # noqa: E731
    assert err(ff) < 0.5 * err(lagging)
    assert all(a.feedforward == 0.0 for o in lagging for a in o.axes)


def test_config_is_a_frozen_value_usable_directly():
    cfg = config_from_parameters(params())
    assert cfg.mode is Mode.FUZZY_PI and cfg.anti_windup is AntiWindup.CLAMPING
    assert cfg.kp == (1.0, 1.0, 1.0) and cfg.ki == (1.0, 0.3, 0.5)
    pi = EndEffectorController(replace(cfg, mode=Mode.PI))
    assert pi.update(0.0, START, (0, 0, 0)).mode is Mode.PI


@pytest.mark.parametrize(
    ('overrides', 'match'),
    [
        ({'kp': None}, r'^kp: missing'),
        ({'ki': [1.0, 0.3]}, r'^ki: expected 3 values'),
        ({'kp': [1.0, -1.0, 1.0]}, r'^kp\[1\]: expected a finite number >= 0'),
        ({'mode': 'pid'}, r"^mode: 'pid' is not one of \['pi', 'fuzzy_pi'\]"),
        ({'anti_windup': 'magic'}, r'^anti_windup: '),
        ({'speed_limit': -1.0}, r'^speed_limit: '),
        ({'speed_limit': 'fast'}, r'^speed_limit: expected a number'),
        ({'feedforward': 'yes'}, r'^feedforward: '),
        ({'rules_path': '/nonexistent/rules.yaml'}, r'^rules_path: cannot read'),
        ({'trajectory_path': None}, r'^trajectory_path: missing'),
    ],
)
def test_malformed_parameters_name_the_key(overrides, match):
    with pytest.raises(ControllerConfigError, match=match):
        config_from_parameters(params(**overrides))


def test_malformed_rule_file_names_the_file_key_and_the_inner_key(tmp_path):
    rules = yaml.safe_load((ROOT / 'config' / 'fuzzy_rules.yaml').read_text())
    rules['rules'][4][0] = 'XL'
    path = tmp_path / 'bad.yaml'
    path.write_text(yaml.safe_dump(rules))
    with pytest.raises(ControllerConfigError, match=r'^rules_path: rules\[4\]\[0\]: unknown set'):
        config_from_parameters(params(rules_path=str(path)))
    rules = yaml.safe_load((ROOT / 'config' / 'fuzzy_rules.yaml').read_text())
    rules['inputs']['s_dot']['signal'] = 'torque'
    path.write_text(yaml.safe_dump(rules))
    with pytest.raises(ControllerConfigError, match=r'inputs.s_dot.signal: .torque. is not one'):
        config_from_parameters(params(rules_path=str(path)))
