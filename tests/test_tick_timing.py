"""The driver's count of ticks answered in time (fuzzypi_sim.tick_timing), the joint limiter of a
realtime driver, and the core's watchdog halting the arm within the limits."""

from __future__ import annotations

import time

import numpy as np
import pytest
from fuzzypi_sim.commands import JointLimiter
from fuzzypi_sim.config import ARM_JOINTS
from fuzzypi_sim.driver_core import DriverCore, DriverParams
from fuzzypi_sim.errors import SimConfigError
from fuzzypi_sim.kinematic import KinematicArm, KinematicConfig
from fuzzypi_sim.tick_timing import TICK_FIELDS, TickTiming, rank_percentile
from test_sim_driver_core import params as driver_params

MS = 1_000_000
# The realtime configuration's limits (config/realtime.yaml)
ACCELERATION = (5.0, 5.0, 5.0, 5.0, 10.0, 10.0, 10.0)
JERK = (250.0, 250.0, 250.0, 250.0, 500.0, 500.0, 500.0)


def test_each_tick_is_judged_by_the_command_it_applied_and_stale_ones_say_why():
    # Ticks every 4 ms, each state out 2 ms after its tick (the plant's step).
    timing = TickTiming(record=True)
    timing.published(0)  # state 0, at start
    timing.tick(1, 4 * MS, 0)  # no command yet: counted, not judged
    timing.published(6 * MS)
    timing.command(7 * MS)  # answers state 1
    timing.tick(2, 8 * MS, 7 * MS)  # in time
    timing.published(10 * MS)
    timing.tick(3, 12 * MS, 7 * MS)  # stale: the answer to state 2 comes at 12.5 ms...
    timing.published(14 * MS)
    timing.command(int(12.5 * MS))  # ...published before state 3: a late answer
    timing.tick(4, 16 * MS, int(12.5 * MS))  # stale: nothing published in [14, 18) ms
    timing.published(18 * MS)
    timing.command(19 * MS)  # answers state 4, so state 3's answer is missing
    timing.tick(5, 20 * MS, 19 * MS)  # in time
    timing.published(22 * MS)
    timing.tick(6, 24 * MS, 19 * MS)  # stale, and nothing comes before the end
    timing.published(26 * MS)
    s = timing.summary()
    assert (s['ticks'], s['judged_ticks'], s['stale_ticks']) == ('6', '5', '3')
    assert (s['stale_late'], s['stale_missing']) == ('1', '1')  # the last one still open
    timing.finish()
    assert timing.summary()['stale_missing'] == '2'
    # Latencies: states 1, 2, 4 (1, 2.5, 1 ms); states 3 and 5 have no command in their window.
    assert (s['latency_p50_ms'], s['latency_max_ms']) == ('1.00', '2.50')
    assert float(s['tick_rate_hz']) == pytest.approx(250.0)
    rows = np.array(timing.take_rows()).reshape(-1, len(TICK_FIELDS))
    assert rows.tolist() == [
        [1, 4 * MS, 0, 0, 6 * MS],
        [2, 8 * MS, 6 * MS, 7 * MS, 10 * MS],
        [3, 12 * MS, 10 * MS, 7 * MS, 14 * MS],
        [4, 16 * MS, 14 * MS, int(12.5 * MS), 18 * MS],
        [5, 20 * MS, 18 * MS, 19 * MS, 22 * MS],
        [6, 24 * MS, 22 * MS, 19 * MS, 26 * MS],
    ]
    assert timing.take_rows() == []  # handed over once


def test_a_tick_whose_state_is_not_out_yet_is_held_back_from_the_rows():
    timing = TickTiming(record=True)
    timing.published(0)
    timing.tick(1, 4 * MS, 0)
    assert timing.take_rows() == []
    timing.published(6 * MS)
    assert timing.take_rows() == [1, 4 * MS, 0, 0, 6 * MS]


def test_a_state_answered_only_after_the_next_one_has_no_latency_and_the_first_answer_counts():
    timing = TickTiming()
    timing.published(10 * MS)
    timing.command(9 * MS)  # published before the state: an answer to an older one
    assert timing.summary()['latency_p50_ms'] == 'nan'
    timing.command(12 * MS)
    timing.command(13 * MS)  # a second command: not this state's first answer
    assert timing.summary()['latency_p50_ms'] == '2.00'
    timing.published(14 * MS)
    timing.published(18 * MS)
    timing.command(19 * MS)
    assert timing.summary()['latency_max_ms'] == '2.00'  # state 14 ms: no latency of its own


def test_rank_percentile_is_a_value_that_occurred():
    assert rank_percentile([1.0, 2.0, 3.0, 4.0], 0.5) == 3.0
    assert rank_percentile([1.0, 2.0, 3.0, 4.0], 0.99) == 4.0
    assert np.isnan(rank_percentile([], 0.5))


# ---- the joint limiter ------------------------------------------------------------------------
def run_limiter(limiter: JointLimiter, commands) -> np.ndarray:
    """The applied velocities, one row per tick, the rest before the first."""
    return np.array([np.zeros(len(commands[0]))] + [limiter(np.asarray(c)) for c in commands])


def rates(v: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    a = np.diff(v, axis=0) / dt
    return a, np.diff(a, axis=0) / dt


def test_the_limiter_reaches_a_command_and_halts_within_acceleration_and_jerk_limits():
    dt = 0.004
    limiter = JointLimiter(7, dt, ACCELERATION, JERK)
    command = [0.17, 0.2, -0.15, 0.19, 0.02, 0.05, 0.09]  # the paper's reach's peak speeds
    v = run_limiter(limiter, [command] * 100 + [[0.0] * 7] * 100)
    a, j = rates(v, dt)
    assert (np.abs(a) <= np.array(ACCELERATION) * (1 + 1e-9)).all()
    assert (np.abs(j) <= np.array(JERK) * (1 + 1e-9)).all()
    assert v[100].tolist() == command  # reached, to the bit
    assert not v[-1].any()  # at rest, exactly
    stopped = int(np.argmax(~np.abs(v[101:]).any(axis=1)))
    assert 0 < stopped < 30  # 0.2 rad/s at 5 rad/s^2, with the jerk ramps: under 0.12 s
    # Without a jerk limit the acceleration limit alone holds: the halt takes 0.2 / 5 s.
    limiter = JointLimiter(7, dt, ACCELERATION)
    v = run_limiter(limiter, [command] * 100 + [[0.0] * 7] * 100)
    a, j = rates(v, dt)
    assert np.abs(a).max(axis=0)[:4].tolist() == pytest.approx([5.0] * 4)
    assert np.abs(j).max() > 1000.0


def test_no_limits_apply_the_command_as_it_is():
    limiter = JointLimiter(7, 0.004)
    assert not limiter.active
    command = np.array([3.0] * 7)
    assert limiter(command) is command


@pytest.mark.parametrize(
    ('accel', 'jerk', 'cause'),
    [((5.0,) * 6, (), '7 finite values'), ((5.0,) * 7, (0.0,) * 7, 'jerk'), ((), JERK, 'needs')],
)
def test_bad_limits_are_refused_naming_the_key(accel, jerk, cause):
    with pytest.raises(SimConfigError, match=cause):
        params(acceleration_limits=accel, jerk_limits=jerk)


# ---- the core: watchdog halt, what it records -------------------------------------------------
class Out:
    def __init__(self) -> None:
        self.lines: list[str] = []

    def publish_state(self, stamp_ns, state) -> None:
        pass

    def publish_status(self, status) -> None:
        pass

    def info(self, message, **_kwargs) -> None:
        self.lines.append(message)

    warning = error = info


def params(**overrides) -> DriverParams:
    """test_sim_driver_core's parameters, realtime, with config/realtime.yaml's limits."""
    realtime = {'mode': 'realtime', 'acceleration_limits': ACCELERATION, 'jerk_limits': JERK}
    return driver_params(**{**realtime, **overrides})


def arm_velocities(arm: KinematicArm) -> np.ndarray:
    state = arm.state()
    return np.array([state.velocities[state.joint_names.index(j)] for j in ARM_JOINTS])


def test_the_realtime_watchdog_halts_the_arm_within_the_limits(monkeypatch):
    import fuzzypi_sim.driver_core as driver_core

    clock = [100.0]  # the watchdog's clock, advanced by hand: one tick per control period
    monkeypatch.setattr(driver_core.time, 'monotonic', lambda: clock[0])
    arm = KinematicArm(KinematicConfig())
    out = Out()
    core = DriverCore(params(), arm, out, out)
    core.start()
    applied = []
    for k in range(200):
        if k < 50:  # the controller answers, then dies
            command = [0.2, -0.2, 0.1, 0.2, 0.05, 0.05, 0.05]
            core.on_command(command, published_ns=time.time_ns())
        core.realtime_tick()
        applied.append(core.limiter.velocity.copy())
        clock[0] += 0.004
    v = np.array([np.zeros(7), *applied])
    a, j = rates(v, 0.004)
    assert (np.abs(a) <= np.array(ACCELERATION) * (1 + 1e-9)).all()
    assert (np.abs(j) <= np.array(JERK) * (1 + 1e-9)).all()
    assert not v[-1].any() and not arm_velocities(arm).any()
    assert any('halting the arm within its acceleration and jerk limits' in m for m in out.lines)
    # Ticks after the controller died applied no command: stale, answers missing.
    s = core.timing.summary()
    assert int(s['judged_ticks']) == 200 and int(s['stale_ticks']) == 150


def test_lockstep_applies_each_answer_as_it_is_whatever_the_limits():
    arm = KinematicArm(KinematicConfig())
    out = Out()
    core = DriverCore(params(mode='lockstep'), arm, out, out)
    assert not core.limiter.active
    for _ in range(10):
        core.lockstep_tick([])
    core.on_command([0.5] * 7)
    assert arm_velocities(arm).tolist() == pytest.approx([0.5] * 7)
