"""The simulated robot's realism settings (fuzzypi_sim.world), each against what it claims.

Real PyBullet throughout. Every setting is off by default (the paper's world); each test switches
one on and checks its effect against the same world without it, or against an exact
construction (the delay: the same commands shifted by N steps; the noise: its own generator).
"""

from __future__ import annotations

import math
import re
import tempfile

import numpy as np
import pytest
from fuzzypi_sim.config import REALISM, WorldConfig
from fuzzypi_sim.errors import SimConfigError
from fuzzypi_sim.settle_cache import SettleCache
from fuzzypi_sim.world import HumanoidWorld, noise_streams
from graph import ROOT

URDF = str(ROOT / 'urdf' / 'thor_rd.urdf')
SETTLE = 1.0  # [s] enough to stand still for these checks (the default 4 s: the 5 kg sway)
GRAVITY = 9.81
ROBOT_MASS = 67.5  # [kg] the URDF's total (tests/test_urdf_thor_rd.py)


def world(**kw) -> HumanoidWorld:
    return HumanoidWorld(WorldConfig(urdf_path=URDF, settle_time=SETTLE, **kw))


def commands(n: int, seed: int) -> np.ndarray:
    """Smooth but different arm commands [rad/s]: a stand-in for a controller's answers."""
    t = np.arange(n)[:, None] * 0.004
    phase = np.random.default_rng(seed).uniform(0, 2 * np.pi, 7)
    return 0.2 * np.sin(2 * np.pi * 0.8 * t + phase)


def run(w: HumanoidWorld, cmds: np.ndarray):
    return [w.state()] + [w.step(c) for c in cmds]


def stacked(states, field: str) -> np.ndarray:
    return np.array([getattr(s, field) for s in states])


def test_every_setting_is_off_by_default():
    cfg = WorldConfig()
    assert cfg.realism == {}
    assert set(REALISM) <= set(WorldConfig.__dataclass_fields__)
    assert WorldConfig(transport_delay=2).realism == {'transport_delay': 2}


NOISY = {
    'encoder_noise': 1e-3,
    'encoder_counts': 4096,
    'gyro_noise': 0.01,
    'accel_noise': 0.05,
    'gyro_bias': (0.001, 0.0, -0.002),
    'transport_delay': 1,
    'push_force': 30.0,
    'push_start': 0.1,
    'push_duration': 0.1,
}


def test_same_seed_same_run_bit_identical():
    cmds = commands(100, 0)
    runs = []
    for _ in range(2):
        with world(noise_seed=4, **NOISY) as w:  # each world settles on its own: nothing shared
            runs.append(run(w, cmds))
    fields = (
        'positions',
        'true_positions',
        'velocities',
        'efforts',
        'torso_position',
        'imu_angular_velocity',
        'imu_linear_acceleration',
        'angular_momentum',
        'cop',
    )
    for field in fields:
        assert np.array_equal(stacked(runs[0], field), stacked(runs[1], field)), field
    with world(noise_seed=5, **NOISY) as w:
        other = run(w, cmds)
    assert not np.array_equal(stacked(runs[0], 'positions'), stacked(other, 'positions'))


@pytest.mark.slow
def test_two_controllers_with_one_seed_see_the_same_noise():
    """Common random numbers: the noise of a step does not depend on what was commanded."""
    n, std = 150, 1e-3
    noise = []
    for seed_of_commands in (1, 2):  # two "controllers": different command sequences
        with world(encoder_noise=std, gyro_noise=0.01, noise_seed=9) as w:
            states = run(w, commands(n, seed_of_commands))
        with world() as w:  # the same commands without noise: the clean gyro
            clean = run(w, commands(n, seed_of_commands))
        noise.append(
            (
                stacked(states, 'positions') - stacked(states, 'true_positions'),
                stacked(states, 'imu_angular_velocity') - stacked(clean, 'imu_angular_velocity'),
            )
        )
    (enc_a, gyro_a), (enc_b, gyro_b) = noise
    # The two runs' joints move differently ...
    with world() as w:
        qa = stacked(run(w, commands(n, 1)), 'true_positions')
    with world() as w:
        qb = stacked(run(w, commands(n, 2)), 'true_positions')
    assert np.abs(qa - qb).max() > 0.01
    # ... and see the same noise, the generator's own draws (to the rounding of q + n - q)
    streams = noise_streams(9)
    expected_enc = np.array([streams['encoder'].normal(0.0, std, enc_a.shape[1]) for _ in enc_a])
    expected_gyro = np.array([streams['gyro'].normal(0.0, 0.01, 3) for _ in gyro_a])
    np.testing.assert_allclose(enc_a, expected_enc, rtol=0, atol=1e-15)
    np.testing.assert_allclose(enc_b, expected_enc, rtol=0, atol=1e-15)
    np.testing.assert_allclose(gyro_a, expected_gyro, rtol=0, atol=1e-12)
    np.testing.assert_allclose(gyro_b, expected_gyro, rtol=0, atol=1e-12)


def test_encoder_quantisation_is_whole_counts():
    with world(encoder_counts=4096) as w:
        s = w.step(np.zeros(7))
    count = 2 * math.pi / 4096
    k = s.positions / count
    np.testing.assert_allclose(k, np.round(k), atol=1e-9)
    assert np.abs(s.positions - s.true_positions).max() <= count / 2 + 1e-12
    assert np.abs(s.positions - s.true_positions).max() > 0


def test_imu_bias_and_noise_have_their_statistics():
    n, bias = 400, np.array([0.004, -0.002, 0.001])
    with world(gyro_noise=0.002, gyro_bias=tuple(bias), accel_bias=(0.0, 0.0, 0.05)) as w:
        noisy = run(w, np.zeros((n, 7)))
    with world() as w:
        clean = run(w, np.zeros((n, 7)))
    d = stacked(noisy, 'imu_angular_velocity') - stacked(clean, 'imu_angular_velocity')
    np.testing.assert_allclose(d.mean(axis=0), bias, atol=4 * 0.002 / math.sqrt(n))
    np.testing.assert_allclose(d.std(axis=0), 0.002, rtol=0.15)
    da = stacked(noisy, 'imu_linear_acceleration') - stacked(clean, 'imu_linear_acceleration')
    np.testing.assert_allclose(da, np.tile([0.0, 0.0, 0.05], (n + 1, 1)), atol=1e-12)


def test_transport_delay_is_the_same_commands_n_steps_later():
    cmds, n = commands(120, 3), 3
    with world(transport_delay=n) as w:
        delayed = run(w, cmds)
    with world() as w:
        shifted = run(w, np.vstack([np.zeros((n, 7)), cmds[:-n]]))
    for field in ('positions', 'velocities', 'angular_momentum', 'torso_position'):
        assert np.array_equal(stacked(delayed, field), stacked(shifted, field)), field


def _rise_steps(w: HumanoidWorld, joint: int, target: float) -> int:
    """Control steps until the joint's velocity reaches 90 % of a step command."""
    cmd = np.zeros(7)
    cmd[joint] = target
    arm = w.joints.arm[joint]
    for k in range(1, 200):
        if w.step(cmd).velocities[arm] / target >= 0.9:
            return k
    return 200


def test_arm_bandwidth_scale_slows_the_velocity_loops():
    with world(payload_mass=5.0) as w:
        fast = _rise_steps(w, 0, -0.3)  # shoulder pitch, the heaviest joint
    with world(payload_mass=5.0, arm_bandwidth_scale=0.2) as w:
        slow = _rise_steps(w, 0, -0.3)
    assert slow >= 3 * fast


def test_arm_torque_scale_caps_the_arm_torque():
    cmd = np.zeros(7)
    cmd[0] = -2.0  # beyond what the shoulder can follow: its torque saturates
    with world(payload_mass=5.0) as w:
        limits = w.effort_limits[w.joints.arm].copy()
        full = np.abs(stacked(run(w, np.tile(cmd, (50, 1))), 'efforts')[:, w.joints.arm])
    with world(payload_mass=5.0, arm_torque_scale=0.4) as w:
        weak = np.abs(stacked(run(w, np.tile(cmd, (50, 1))), 'efforts')[:, w.joints.arm])
        np.testing.assert_allclose(w.effort_limits[w.joints.arm], 0.4 * limits)
    assert full[:, 0].max() == pytest.approx(limits[0])
    assert weak[:, 0].max() == pytest.approx(0.4 * limits[0])
    assert (weak <= 0.4 * limits + 1e-9).all()


def test_lower_body_compliance_lets_the_torso_lean_further():
    lean = {}
    for scale in (1.0, 0.5):
        with HumanoidWorld(
            WorldConfig(
                urdf_path=URDF,
                payload_mass=5.0,
                lower_body_stiffness_scale=scale,
                lower_body_damping_scale=scale,
            )
        ) as w:
            s = w.state()
            assert not s.fallen
            lean[scale] = math.degrees(s.torso_pitch)
    assert lean[1.0] == pytest.approx(0.98, abs=0.05)  # the stiff stance with the tool
    assert lean[0.5] > 2.5 * lean[1.0]


def test_a_push_moves_the_torso_and_the_centre_of_pressure():
    n = 200  # 0.8 s
    with world(push_force=100.0, push_direction=(1.0, 0.0, 0.0), push_start=0.2,
               push_duration=0.2) as w:  # fmt: skip
        pushed = run(w, np.zeros((n, 7)))
    with world() as w:
        still = run(w, np.zeros((n, 7)))
    before = slice(0, 50)  # up to 0.2 s: nothing yet
    for field in ('torso_position', 'cop'):
        assert np.array_equal(stacked(pushed, field)[before], stacked(still, field)[before])
    dx = stacked(pushed, 'torso_position')[:, 0] - stacked(still, 'torso_position')[:, 0]
    assert dx[100] > 0.003  # pushed forward by millimetres at 0.4 s
    cop_x = stacked(pushed, 'cop')[:, 0]
    assert cop_x.max() > stacked(still, 'cop')[:, 0].max() + 0.05  # the feet resist: CoP forward
    assert not pushed[-1].fallen


@pytest.mark.slow
def test_a_payload_picked_up_mid_run_weighs_from_then_on():
    with world(payload_mass=5.0, payload_pickup_time=0.4) as w:
        before = w.state()
        states = run(w, np.zeros((750, 7)))  # 3 s
    with world() as w:
        empty = w.state()
    with HumanoidWorld(WorldConfig(urdf_path=URDF, payload_mass=5.0)) as w:
        loaded = w.state()
    assert before.torso_pitch == pytest.approx(empty.torso_pitch, abs=math.radians(0.02))
    w_before = states[99].foot_forces.sum()  # 0.396 s: not yet
    w_after = states[-1].foot_forces.sum()
    assert w_before == pytest.approx(ROBOT_MASS * GRAVITY, rel=0.01)
    assert w_after - w_before == pytest.approx(5.0 * GRAVITY, rel=0.05)
    # the stance it sways about (the mean of the last second) is that of the robot holding it
    lean = np.mean([s.torso_pitch for s in states[-250:]])
    assert lean == pytest.approx(loaded.torso_pitch, abs=math.radians(0.1))


def test_a_picked_up_payload_is_in_the_servos_inertia():
    """PyBullet's calculateMassMatrix keeps the masses of its first call: the world adds the
    payload picked up since, so its servos see what a world loaded with it sees."""
    import pybullet as pb

    with world(payload_mass=5.0, payload_pickup_time=0.1) as w:
        run(w, commands(20, seed=3))  # 0.08 s: not yet
        before = w.upper_body_inertia()
        states = run(w, commands(30, seed=4))  # to 0.2 s
        after = w.upper_body_inertia()
        base = pb.getBasePositionAndOrientation(w.body, physicsClientId=w.client)
        q, qd = states[-1].true_positions, states[-1].velocities
        with HumanoidWorld(WorldConfig(urdf_path=URDF, payload_mass=5.0)) as loaded:
            c = loaded.client
            for j, qj, vj in zip(loaded._movable, q, qd, strict=True):
                pb.resetJointState(loaded.body, j, qj, vj, physicsClientId=c)
            pb.resetBasePositionAndOrientation(loaded.body, *base, physicsClientId=c)
            loaded._read_joints()
            want = loaded.upper_body_inertia()
    assert np.abs(after - before).max() > 0.1 * np.abs(want).max()  # it weighs on the joints
    np.testing.assert_allclose(after, want, rtol=0.0, atol=1e-6 * np.abs(want).max())


def test_balance_read_out_standing():
    with HumanoidWorld(WorldConfig(urdf_path=URDF, payload_mass=5.0)) as w:
        s = w.state()
    assert s.foot_forces.sum() == pytest.approx((ROBOT_MASS + 5.0) * GRAVITY, rel=0.005)
    assert (s.foot_forces > 100).all()  # both feet carry weight
    poly = s.support_polygon
    # both soles (0.24 x 0.12 m boxes) side by side: the hull spans 0.24 m along x
    assert np.ptp(poly[:, 0]) == pytest.approx(0.24, abs=0.002)
    x, y = s.cop[:2]
    assert poly[:, 0].min() < x < poly[:, 0].max() and poly[:, 1].min() < y < poly[:, 1].max()
    assert s.cop[2] == pytest.approx(0.0, abs=1e-6)
    # counter-clockwise: positive area (shoelace)
    area = 0.5 * np.sum(poly[:, 0] * np.roll(poly[:, 1], -1) - np.roll(poly[:, 0], -1) * poly[:, 1])
    assert area > 0.24 * 0.12 * 2 * 0.99


def test_the_settle_cache_continues_bit_identically():
    cfg = WorldConfig(urdf_path=URDF, payload_mass=2.0, settle_time=0.5)
    cmds = commands(80, 7)
    with SettleCache() as cache:
        with HumanoidWorld(cfg, cache) as w:
            settled = run(w, cmds)  # settled, then cached
            w.reset()  # restored from the cache
            again = run(w, cmds)
        assert len(cache) == 1
        with HumanoidWorld(cfg, cache) as w:  # a new world, restored from the cache
            restored = run(w, cmds)
        assert len(cache) == 1
        folder = cache.folder
        assert folder is not None
        assert len(list(folder.glob('*.bullet'))) == 1
    assert not folder.exists()  # closing the cache removes its files
    for field in ('positions', 'velocities', 'efforts', 'angular_momentum', 'cop'):
        assert np.array_equal(stacked(settled, field), stacked(again, field)), field
        assert np.array_equal(stacked(settled, field), stacked(restored, field)), field


def test_a_world_without_a_cache_keeps_its_own_and_removes_it_on_close(tmp_path, monkeypatch):
    # A temporary folder of this test's own: the other pytest worker's worlds make theirs too.
    monkeypatch.setattr(tempfile, 'tempdir', str(tmp_path))
    with world() as w:
        w.reset()  # restored from the world's own cache
        mine = list(tmp_path.glob('fuzzypi_settled_*'))
        assert len(mine) == 1
    assert not any(p.exists() for p in mine)


@pytest.mark.parametrize(
    ('values', 'key'),
    [
        ({'encoder_counts': 1}, 'encoder_counts'),
        ({'encoder_noise': -1e-3}, 'encoder_noise'),
        ({'transport_delay': -1}, 'transport_delay'),
        ({'arm_bandwidth_scale': 0.0}, 'arm_bandwidth_scale'),
        ({'arm_torque_scale': -0.5}, 'arm_torque_scale'),
        ({'lower_body_stiffness_scale': 0.0}, 'lower_body_stiffness_scale'),
        ({'push_force': 10.0, 'push_direction': (0.0, 0.0, 0.0)}, 'push_direction'),
        ({'push_duration': -0.1}, 'push_duration'),
        ({'payload_pickup_time': 2.0}, 'payload_pickup_time'),
        ({'gyro_bias': (0.0, math.nan, 0.0)}, 'gyro_bias'),
    ],
)
def test_bad_realism_settings_name_their_key(values, key):
    with pytest.raises(SimConfigError, match=key):
        WorldConfig(**values)


def test_a_fractional_count_parameter_is_refused():
    with pytest.raises(SimConfigError, match='transport_delay'):
        WorldConfig.from_parameters({'transport_delay': 1.5})
    assert WorldConfig.from_parameters({'transport_delay': 2.0}).transport_delay == 2


def test_the_plants_own_cross_product_is_numpys_bit_for_bit():
    from fuzzypi_sim.momentum import cross

    rng = np.random.default_rng(0)
    a, b = rng.normal(size=(2, 10_000, 3)) * rng.uniform(1e-6, 1e3, size=(2, 10_000, 1))
    assert np.array_equal(cross(a, b), np.cross(a, b))
    assert np.array_equal(cross(a[0], b[0]), np.cross(a[0], b[0]))


# ---------------------------------------------------------------- the same realism in sim_node
SIM_REALISM = {
    'encoder_noise': 1e-4,
    'encoder_counts': 4096,
    'gyro_noise': 0.002,
    'gyro_bias': (0.001, 0.0, -0.001),
    'transport_delay': 2,
    'arm_bandwidth_scale': 0.5,
    'lower_body_stiffness_scale': 0.6,
    'push_force': 50.0,
    'push_start': 0.05,
    'push_duration': 0.05,
    'payload_mass': 2.0,
    'payload_pickup_time': 0.1,
    'noise_seed': 8,
}


@pytest.mark.graph
def test_sim_node_runs_the_same_realism_as_the_in_process_world():
    """sim_node over DDS with every kind of realism on gives the in-process world's numbers."""
    from test_sim_node import run_lockstep, sine_commands

    def ros(value):  # a -p value: a tuple as a YAML list
        if isinstance(value, tuple):
            return '[' + ','.join(str(float(v)) for v in value) + ']'
        return value

    peer, _ = run_lockstep(
        sine_commands, stop_after=0.2, **{k: ros(v) for k, v in SIM_REALISM.items()}
    )
    with HumanoidWorld(WorldConfig(**SIM_REALISM)) as w:
        states = [w.state()] + [w.step(sine_commands(k)) for k in range(50)]
    published = np.array([m.position for m in peer.joint_states])
    assert np.array_equal(published, stacked(states, 'positions'))
    gyro = np.array([[m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z]
                     for m in peer.imus])  # fmt: skip
    assert np.array_equal(gyro, stacked(states, 'imu_angular_velocity'))


@pytest.mark.parametrize(
    ('key', 'value', 'cause'),
    [
        ('transport_delay', -1, 'transport_delay must be a whole number >= 0'),
        ('encoder_counts', 1, 'encoder_counts must be 0'),
        ('arm_torque_scale', 0.0, 'arm_torque_scale must be > 0'),
        ('payload_pickup_time', 3.0, 'payload_pickup_time 3.0 s needs a payload_mass'),
    ],
)
def test_a_bad_realism_setting_is_refused_naming_it(key, value, cause):
    """What sim_node builds its world from (WorldConfig.from_parameters, as the batch does): a
    refusal sim_node turns into exit 2 (tests/test_sim_node.py starts it once for that)."""
    from fuzzypi_sim.errors import SimError

    with pytest.raises(SimError, match=re.escape(cause)):
        WorldConfig.from_parameters({key: value})
