"""The humanoid on both engines (fuzzypi_sim.plants): the guarantees both plants give, and what
the MuJoCo plant must get right on its own.

Where the guarantee is the same (determinism, the settle cache, the URDF's limits, the realism's
effects, the standing figures' parity goals), one test runs on both engines; the MuJoCo-only
checks compare the plant with MuJoCo's own computation of the same quantity.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from fuzzypi_experiments.batch import case_parameters, simulate
from fuzzypi_experiments.experiment import experiment_cases
from fuzzypi_sim.config import MujocoOptions, WorldConfig
from fuzzypi_sim.errors import SimConfigError
from fuzzypi_sim.mujoco_world import MujocoWorld
from fuzzypi_sim.plants import humanoid_world
from fuzzypi_sim.settle_cache import SettleCache
from fuzzypi_sim.world import HumanoidWorld
from graph import ROOT

URDF = str(ROOT / 'urdf' / 'thor_rd.urdf')
SETTLE = 0.5  # [s] enough for these checks (the default 4 s lets the 5 kg sway die out)
ENGINES = ('pybullet', 'mujoco')
ROBOT_MASS = 67.5  # [kg] the URDF's total (tests/test_urdf_thor_rd.py)
FIELDS = ('positions', 'velocities', 'efforts', 'torso_position', 'torso_orientation',
          'imu_angular_velocity', 'imu_linear_acceleration', 'angular_momentum', 'cop',
          'support_polygon', 'foot_forces', 'ee_position', 'torso_velocity')  # fmt: skip


# a payload picked up, a push, the sensors' noise, a transport delay
REALISM = {
    'payload_mass': 3.0,
    'push_force': 80.0,
    'push_duration': 0.1,
    'encoder_noise': 1e-4,
    'gyro_noise': 0.002,
    'accel_noise': 0.01,
    'transport_delay': 2,
}


def config(engine: str, **kw) -> WorldConfig:
    return WorldConfig(
        engine=engine, urdf_path=URDF, settle_time=kw.pop('settle_time', SETTLE), **kw
    )


def commands(n: int, seed: int) -> np.ndarray:
    """Smooth but different arm commands [rad/s]: a stand-in for a controller's answers."""
    t = np.arange(n)[:, None] * 0.004
    phase = np.random.default_rng(seed).uniform(0, 2 * np.pi, 7)
    return 0.2 * np.sin(2 * np.pi * 0.8 * t + phase)


def run(world, cmds: np.ndarray) -> list:
    return [world.state()] + [world.step(c) for c in cmds]


def same(a: list, b: list) -> bool:
    return all(
        np.array_equal(getattr(x, f), getattr(y, f), equal_nan=True)
        for x, y in zip(a, b, strict=True)
        for f in FIELDS
    )


def test_the_engine_picks_the_plant():
    with humanoid_world(config('mujoco', settle_time=0.004)) as w:
        assert isinstance(w, MujocoWorld)
    with humanoid_world(config('pybullet', settle_time=0.004)) as w:
        assert isinstance(w, HumanoidWorld)
    assert WorldConfig().engine == 'pybullet'


def test_a_bad_engine_or_mujoco_option_is_named():
    with pytest.raises(SimConfigError, match='engine'):
        WorldConfig(engine='ode')
    with pytest.raises(SimConfigError, match=r'mujoco\.cone'):
        WorldConfig.from_parameters({'mujoco.cone': 'round'})
    with pytest.raises(SimConfigError, match=r'mujoco\.contact_solref'):
        WorldConfig.from_parameters({'mujoco.contact_solref': [0.0, 1.0]})
    got = WorldConfig.from_parameters({'engine': 'mujoco', 'mujoco.iterations': 20})
    assert got.engine == 'mujoco' and got.mujoco == MujocoOptions(iterations=20)


@pytest.mark.parametrize('engine', ENGINES)
def test_same_config_and_commands_give_bit_identical_states(engine):
    cfg = config(engine, payload_pickup_time=0.1, push_start=0.05, **REALISM)
    cmds = commands(60, 3)
    with SettleCache() as cache:
        with humanoid_world(cfg, cache) as w:
            first = run(w, cmds)  # settled, then cached
            w.reset()  # restored from the cache
            again = run(w, cmds)
        with humanoid_world(cfg) as w:  # its own cache: settled afresh
            fresh = run(w, cmds)
    assert same(first, again)
    assert same(first, fresh)
    with humanoid_world(cfg) as w:
        other = run(w, commands(60, 4))
    assert not same(first, other)  # the comparison sees a difference


def test_the_compiled_mujoco_loop_is_the_python_loop_bit_for_bit():
    """fuzzypi_native.MujocoPlant against MujocoWorld's Python loop (compiled=False), its oracle:
    the settle, then a pick-up and a push inside control periods, noise, delay; every field of
    every state."""
    # the pick-up inside a control period: the compiled loop splits there
    cfg = config('mujoco', payload_pickup_time=0.103, push_start=0.051, **REALISM)
    cmds = commands(80, 5) * 3  # fast enough to shift the feet's contacts
    runs = {}
    for compiled in (True, False):
        with MujocoWorld(cfg, compiled=compiled) as w:  # each its own cache: each settles
            runs[compiled] = run(w, cmds)
            assert (w._core is not None) is compiled
    assert same(runs[True], runs[False])
    for a, b in zip(runs[True], runs[False], strict=True):
        assert np.array_equal(a.true_positions, b.true_positions)
        assert a.fallen == b.fallen
    assert all(len(s.support_polygon) >= 4 for s in runs[True])  # the feet are down
    with MujocoWorld(cfg, compiled=True) as w:
        other = run(w, commands(80, 6) * 3)
    assert not same(runs[True], other)  # the comparison sees a difference


@pytest.mark.parametrize('engine', ENGINES)
def test_commands_are_clamped_to_the_urdf_velocity_limits_and_torques_to_effort(engine):
    sign = np.where(np.arange(7) % 2, 1.0, -1.0)
    runs = []
    for scale in (50.0, None):  # far beyond every limit; then exactly at the limits
        with humanoid_world(config(engine)) as w:
            cmd = sign * (w.velocity_limits if scale is None else scale)
            states = run(w, np.tile(cmd, (60, 1)))
            assert all(np.all(np.abs(s.efforts) <= w.effort_limits) for s in states)
            saturated = any(np.any(np.abs(s.efforts) == w.effort_limits) for s in states)
        runs.append(states)
    assert same(*runs)  # a command beyond a limit acts as the limit itself
    assert saturated  # and the torques met their limits on the way


def test_both_engines_name_the_same_joints_and_limits():
    with (
        HumanoidWorld(config('pybullet', settle_time=0.004)) as pb,
        MujocoWorld(config('mujoco', settle_time=0.004)) as mj,
    ):
        assert pb.joint_names == mj.joint_names
        for name in ('lower', 'upper', 'effort_limits', 'velocity_limits_all'):
            assert np.array_equal(getattr(pb, name), getattr(mj, name)), name
        assert np.array_equal(pb.joints.kp, mj.joints.kp)
        assert np.array_equal(pb.joints.friction, mj.joints.friction)
        assert float(np.sum(mj.model.body_mass)) == pytest.approx(ROBOT_MASS, rel=1e-12)


def test_standing_figures_meet_the_parity_goals():
    """Static figures within 2 mm and 5 % of PyBullet's (the issue's goals), after the settle."""
    states = {}
    for engine in ENGINES:
        with humanoid_world(config(engine, settle_time=2.0)) as w:
            states[engine] = w.state()
    pb, mj = states['pybullet'], states['mujoco']
    assert abs(mj.torso_position[2] - pb.torso_position[2]) < 0.002
    assert np.all(np.abs(mj.cop[:2] - pb.cop[:2]) < 0.002), (mj.cop, pb.cop)
    assert np.all(np.abs(mj.foot_forces / pb.foot_forces - 1) < 0.05)
    assert mj.foot_forces.sum() == pytest.approx(ROBOT_MASS * 9.81, rel=0.01)


def test_mujoco_momentum_is_mujocos_own_subtree_momentum_about_the_torso():
    """The per-body sum of fuzzypi_sim.momentum against MuJoCo's subtree momentum about the
    subtree's centre of mass, moved to the torso origin: L_o = L_c + M (c - o) x v_c."""
    with MujocoWorld(config('mujoco', payload_mass=5.0)) as w:
        for c in commands(40, 1) * 4:
            s = w.step(c)
        m, d = w.model, w.data
        mujoco.mj_subtreeVel(m, d)
        b = w.torso_body
        c, v = d.subtree_com[b], d.subtree_linvel[b]
        want = d.subtree_angmom[b] + m.body_subtreemass[b] * np.cross(c - d.xpos[b], v)
    assert np.linalg.norm(s.angular_momentum) > 0.1  # the arm moved
    np.testing.assert_allclose(s.angular_momentum, want, rtol=1e-9, atol=1e-12)


def test_mujoco_pick_up_keeps_the_state_and_adds_the_mass():
    cfg = config('mujoco', payload_mass=5.0, payload_pickup_time=0.004)
    with MujocoWorld(cfg) as w:
        before = w.step(np.zeros(7))
        assert w.model.body_mass[w.body_of['payload']] < 1e-3
        after = w.step(np.zeros(7))  # picked up during this period
        assert w.model.body_mass[w.body_of['payload']] == 5.0
        assert float(np.sum(w.model.body_mass)) == pytest.approx(ROBOT_MASS + 5.0, abs=1e-5)
    moved = np.abs(after.true_positions - before.true_positions).max()
    assert moved < 1e-3  # the posture went on from where it was


@pytest.mark.parametrize('engine', ENGINES)
def test_a_push_moves_the_torso_its_way(engine):
    push = {'push_force': 150.0, 'push_direction': (0.0, 1.0, 0.0), 'push_duration': 0.2}
    with humanoid_world(config(engine)) as calm, humanoid_world(config(engine, **push)) as shoved:
        for _ in range(60):
            a, b = calm.step(np.zeros(7)), shoved.step(np.zeros(7))
    assert b.torso_position[1] - a.torso_position[1] > 0.002
    assert (
        abs(b.torso_position[0] - a.torso_position[0]) < b.torso_position[1] - a.torso_position[1]
    )


def test_the_same_seed_gives_a_bit_identical_batch_run_on_mujoco():
    case = next(c for c in experiment_cases()[0] if c.name == 'mass_fuzzy_pi')
    sim, ik, ctl = case_parameters(case, engine='mujoco')
    noisy = {'encoder_noise': 1e-4, 'gyro_noise': 0.002, 'accel_noise': 0.01, 'settle_time': 0.5}
    runs = [
        simulate('seeded', {**sim, **noisy, 'noise_seed': seed}, ik, ctl, 0.4).series
        for seed in (7, 7, 8)
    ]
    assert np.array_equal(runs[0].measured, runs[1].measured)
    assert np.array_equal(runs[0].command, runs[1].command)
    assert not np.array_equal(runs[0].measured, runs[2].measured)  # the seed matters


def test_the_compiled_mujoco_loop_refuses_inputs_of_the_wrong_shape_by_name():
    with MujocoWorld(config('mujoco', settle_time=0.004)) as w:
        n = len(w.joint_names)
        with pytest.raises(ValueError, match='cmd'):
            w._core.physics_steps(np.zeros(6), 0, 1, np.empty(n), np.empty(n), np.empty(n))
        with pytest.raises(ValueError, match='tau'):
            w._core.physics_steps(np.zeros(7), 0, 1, np.empty(n), np.empty(n), np.empty(n - 1))
        with pytest.raises(ValueError, match='force'):
            w._core.set_push(0, 1, np.zeros(2))
