"""The ROS-free core of a driver node: lockstep and realtime stepping, counters, status.

A driver owns a *plant* (:class:`~fuzzypi_sim.state.Plant`: ``HumanoidWorld``,
``MujocoWorld``, ``ArmWorld`` or ``KinematicArm``) and honours the driver contract
(docs/driver-contract.md): it publishes the state of control step k stamped
t_k = k * control_period, and takes one arm velocity command per step
(``/arm_controller/commands``, rad/s, ``arm_joints`` order). :class:`DriverCore` is that
behaviour without rclpy; the node (:mod:`fuzzypi_sim.driver`) only wires topics, timers and the
reset service to it and turns what it publishes into messages (:mod:`fuzzypi_sim.messages`).

Timing modes (``DriverParams.mode``):

* ``lockstep``: wait (wall clock) until the graph is there, publish step 0, then for each step
  wait for the one command that answers it, step the plant, publish the next step. No answer
  within ``lockstep_resend_timeout`` wall seconds: warn and publish the same state again.
  A command that comes when none is awaited is counted as unexpected and ignored.
* ``realtime``: step every ``control_period`` of wall time with the latest valid command; the
  watchdog halts the arm when no valid command *arrived* for ``command_timeout`` s (0 = off).
  What is applied keeps within ``acceleration_limits`` and ``jerk_limits`` (empty: none;
  :class:`~fuzzypi_sim.commands.JointLimiter`), the halt included. Lockstep applies each answer
  as it is (the paper's runs).

How the graph keeps up, by the driver's own count (ticks answered in time, late or missing
answers, latency, the plant's step): :class:`~fuzzypi_sim.tick_timing.TickTiming`.

Bad commands (wrong length, NaN/inf, bytes that do not parse) are rejected and counted, and the
arm gets zero velocity (in lockstep that still answers the step); over-limit values are clamped
and counted.

Stamps are integer nanoseconds (:mod:`fuzzypi_common.stamps`); a reset keeps them increasing.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from fuzzypi_common.stamps import period_ns

from fuzzypi_sim.commands import (
    CommandCounters,
    CommandWatchdog,
    JointLimiter,
    Verdict,
    check_command,
    malformed_command,
)
from fuzzypi_sim.errors import SimConfigError
from fuzzypi_sim.state import Plant, WorldState
from fuzzypi_sim.tick_timing import TickTiming

EXIT_FALLEN = 3  # exit code when the robot fell in a run with stop_after
# Lockstep start: the graph must be complete on this many 0.1 s ticks in a row. Our side matching
# the peers says nothing of the peers matching each other (the recorder and the controller's
# outputs): 1 s of grace (with 0.3 s, a loaded 2-core machine once lost a run's first 24
# controller outputs from its bag).
GRAPH_GRACE_TICKS = 10
STALE_WINDOW_NS = 10**10  # a reception stamp older than this (10 s) is not trusted as a clock
TORSO_STATES = ('truth', 'estimator')  # DriverParams.torso_state


@dataclass(frozen=True)
class DriverParams:
    """The timing and framing parameters every driver node has."""

    mode: str
    control_period: float
    lockstep_resend_timeout: float
    command_timeout: float
    stop_after: float
    world_frame: str
    base_link: str
    arm_joints: tuple[str, ...]
    lockstep_min_subscribers: int = 1
    # truth: the driver also publishes its ground truth on /torso/pose and
    # /torso/angular_momentum (the paper's reproduction); estimator: only the real-driver
    # contract, those two left to estimator_node. /truth/torso/* are published in both.
    torso_state: str = 'truth'
    # [rad/s^2], [rad/s^3] per arm joint, arm_joints order: what a realtime driver applies keeps
    # within them, its watchdog's halt included; empty = none. Unused in lockstep.
    acceleration_limits: tuple[float, ...] = ()
    jerk_limits: tuple[float, ...] = ()
    # Realtime: wall s to wait, before the first tick, for the graph lockstep's step 0 waits for
    # (a robot enabled once its controllers are up); 0 = tick at once. Unused in lockstep.
    realtime_start_timeout: float = 0.0

    def __post_init__(self) -> None:
        if self.mode not in ('lockstep', 'realtime'):
            raise SimConfigError(f"mode must be 'lockstep' or 'realtime', got {self.mode!r}")
        if self.torso_state not in TORSO_STATES:
            raise SimConfigError(
                f"torso_state must be 'truth' or 'estimator', got {self.torso_state!r}"
            )
        if not (math.isfinite(self.control_period) and self.control_period > 0):
            raise SimConfigError(f'control_period must be > 0 s, got {self.control_period}')
        if not math.isfinite(self.realtime_start_timeout) or self.realtime_start_timeout < 0:
            raise SimConfigError(
                f'realtime_start_timeout must be >= 0 s (0: tick at once), got '
                f'{self.realtime_start_timeout}'
            )
        if not math.isfinite(self.command_timeout) or self.command_timeout < 0:
            raise SimConfigError(
                f'command_timeout must be >= 0 s (0 disables the watchdog), got '
                f'{self.command_timeout}'
            )
        if not self.lockstep_resend_timeout > 0:
            raise SimConfigError(
                f'lockstep_resend_timeout must be > 0 s, got {self.lockstep_resend_timeout}'
            )
        if not self.stop_after >= 0:
            raise SimConfigError(f'stop_after must be >= 0 s (0 = forever), got {self.stop_after}')
        if not self.arm_joints:
            raise SimConfigError("'arm_joints' parameter is empty")
        if self.lockstep_min_subscribers < 1:
            raise SimConfigError(
                f'lockstep_min_subscribers must be >= 1, got {self.lockstep_min_subscribers}'
            )
        for key, limits in (
            ('arm_acceleration_limits', self.acceleration_limits),
            ('arm_jerk_limits', self.jerk_limits),
        ):
            if limits and (
                len(limits) != len(self.arm_joints)
                or not all(math.isfinite(v) and v > 0 for v in limits)
            ):
                raise SimConfigError(
                    f'{key}: expected {len(self.arm_joints)} finite values > 0 (one per arm '
                    f'joint) or none, got {list(limits)}'
                )
        if self.jerk_limits and not self.acceleration_limits:
            raise SimConfigError('arm_jerk_limits: needs arm_acceleration_limits too')


@dataclass(frozen=True)
class DriverStatus:
    """What ``/diagnostics`` reports: the robot's state and the driver's counters."""

    stamp_ns: int  # of the current step
    fallen: bool
    values: dict[str, str]  # key -> value, in the order they are reported


class Output(Protocol):
    """Where the core's messages go (the node's publishers)."""

    def publish_state(self, stamp_ns: int, state: WorldState) -> None: ...
    def publish_status(self, status: DriverStatus) -> None: ...


class Log(Protocol):
    """A logger with rclpy's call signature (``throttle_duration_sec=`` and the like)."""

    def info(self, message: str, **kwargs: Any) -> Any: ...
    def warning(self, message: str, **kwargs: Any) -> Any: ...
    def error(self, message: str, **kwargs: Any) -> Any: ...


class DriverCore:
    """The stepping, the command checks, the counters and the status of one driver.

    The node calls :meth:`lockstep_tick` (0.1 s wall timer) or :meth:`realtime_tick` (every
    control period), :meth:`on_command` for each command, :meth:`reset` for ``~/reset`` and
    :meth:`status` for ``/diagnostics``; the core publishes through ``output`` and logs to ``log``.
    """

    def __init__(self, params: DriverParams, plant: Plant, output: Output, log: Log) -> None:
        self.params = params
        self.plant = plant
        self._out = output
        self._log = log
        self.period_ns = period_ns(params.control_period)
        self._stop_ns = period_ns(params.stop_after)
        self._steps_per_s = max(1, round(1.0 / params.control_period))
        self.limits = np.asarray(plant.velocity_limits, dtype=float)
        self.counters = CommandCounters()
        self.exit_code: int | None = None
        self.offset = 0  # steps before the last reset: stamps keep increasing across resets
        self.state = plant.state()
        self.started = False
        self.awaiting = False
        self.last_step = False  # stop_after reached: the state out is the run's last
        self.fallen = False
        self._graph_ticks = 0
        self._published_at = 0.0
        self._published_wall_ns = 0  # system clock, the clock of DDS reception timestamps
        self._progress_wall = time.monotonic()
        self._progress_step = 0
        self._rt_command = np.zeros(len(self.limits))
        self._command_ns = 0  # publish time of the command applied next (0: none)
        self._watchdog = CommandWatchdog(params.command_timeout)
        realtime = params.mode == 'realtime'
        self.limiter = JointLimiter(
            len(self.limits),
            params.control_period,
            params.acceleration_limits if realtime else (),
            params.jerk_limits if realtime else (),
        )
        self.timing = TickTiming(record=realtime)
        self.watchdog_tripped = False

    @property
    def step(self) -> int:
        """The current step, counted over resets (its stamp is ``step * period_ns``)."""
        return self.offset + self.state.step

    # ---- lockstep -----------------------------------------------------------------------------
    def lockstep_tick(self, missing: Sequence[str]) -> None:
        """Wall-clock tick: start once nothing is ``missing``; re-publish an unanswered step."""
        if not self.started:
            if missing:
                self._graph_ticks = 0
                self._log.info(
                    f'lockstep: waiting for {", ".join(missing)}', throttle_duration_sec=2.0
                )
                return
            # Our side has matched the peers; give their side (the command publisher matching
            # our subscription) a few ticks too, or the answer to step 0 may go nowhere.
            self._graph_ticks += 1
            if self._graph_ticks < GRAPH_GRACE_TICKS:
                return
            self._log.info('lockstep: graph complete, publishing step 0')
            self.start()
            return
        if self.awaiting and time.monotonic() - self._published_at > (
            self.params.lockstep_resend_timeout
        ):
            if self.last_step:
                self._log.warning(
                    f'lockstep: no answer to the last step {self.step} within '
                    f'{self.params.lockstep_resend_timeout} s; finishing without it'
                )
                self.awaiting = False
                self._finish()
                return
            self._log.warning(
                f'lockstep: no command for step {self.step} within '
                f'{self.params.lockstep_resend_timeout} s, publishing it again'
            )
            self.publish_state()

    def start(self) -> None:
        """Publish the first state (lockstep: once the graph is there; realtime: at once)."""
        self.started = True
        self.publish_state()

    # ---- commands -----------------------------------------------------------------------------
    def on_command(
        self,
        values: Sequence[float],
        received_ns: int = 0,
        malformed: str = '',
        published_ns: int = 0,
    ) -> None:
        """One command; ``received_ns`` / ``published_ns``: the middleware's reception and source
        times (system clock), 0 if unknown; ``malformed``: why the message's bytes did not parse
        (``values`` then unused)."""
        arrival = time.monotonic()
        stamp = published_ns or received_ns or time.time_ns()  # what identifies it in a bag
        self.timing.command(stamp)
        # A command the middleware received before the awaited state was even published cannot
        # answer it: it is a second answer to an earlier (re-published) state. Dropping it keeps
        # the lockstep pipeline from shifting by one step.
        stale = (
            0 < received_ns < self._published_wall_ns
            and time.time_ns() - received_ns < STALE_WINDOW_NS
        )
        if self.params.mode == 'lockstep' and (not self.awaiting or stale):
            self.counters.unexpected += 1
            why = (
                f'received before step {self.step} was published: a second answer to an earlier '
                f'state'
                if self.awaiting
                else 'while none is awaited'
            )
            self._log.warning(
                f'command {why} (unexpected: {self.counters.unexpected}), ignored',
                throttle_duration_sec=1.0,
            )
            return
        if malformed:
            check = malformed_command(malformed, len(self.limits))
        else:
            check = check_command(values, self.limits)
        self.counters.count(check.verdict)
        if check.verdict != Verdict.OK:
            self._log.warning(
                f'{"rejected" if check.verdict.rejected else "clamped"} arm command: '
                f'{check.reason} ({self.counters.summary()})',
                throttle_duration_sec=1.0,
            )
        if self.params.mode == 'lockstep':
            self.awaiting = False
            if self.last_step:
                self._finish()  # the answer to the last state: the run is complete
            else:
                self.advance(check.velocities, stamp)
        else:
            self._rt_command, self._command_ns = check.velocities, stamp
            if not check.verdict.rejected:
                self._watchdog.feed(arrival)

    # ---- realtime -----------------------------------------------------------------------------
    def realtime_tick(self) -> None:
        """One control period of wall time: step with the latest valid command (or zero)."""
        if self.fallen or self.exit_code is not None:
            return
        if self._watchdog.expired(time.monotonic()):
            if not self.watchdog_tripped and self._watchdog.fed:
                how = (
                    'halting the arm within its acceleration and jerk limits'
                    if self.limiter.active
                    else 'arm velocities zeroed'
                )
                self._log.warning(
                    f'watchdog: no valid command for {self.params.command_timeout} s, {how}'
                )
            elif not self.watchdog_tripped:
                self._log.info('watchdog: no command yet, the arm holds still')
            self.watchdog_tripped = True
            command, command_ns = np.zeros(len(self.limits)), 0
        else:
            if self.watchdog_tripped:
                self._log.info('watchdog: commands are back')
            self.watchdog_tripped = False
            command, command_ns = self._rt_command, self._command_ns
        self.advance(self.limiter(command), command_ns)

    # ---- stepping and publishing --------------------------------------------------------------
    def advance(self, velocities: np.ndarray, command_ns: int = 0) -> None:
        """Step the plant one control period with ``velocities`` (of the command published at
        ``command_ns``, 0: none) and publish the new state (or stop, or fall)."""
        if self.fallen or self.exit_code is not None:
            return
        self.timing.tick(self.step + 1, time.time_ns(), command_ns)
        started = time.perf_counter()
        self.state = self.plant.step(velocities)
        self.timing.stepped(time.perf_counter() - started)
        step = self.step
        if step % self._steps_per_s == 0:
            self._log_progress(step)
        if self.state.fallen:
            self.fallen = True
            self.timing.no_state()
            self._log.error(
                f'the robot fell at sim_time={step * self.params.control_period:.3f} s: '
                f'stepping stopped (call ~/reset to stand it up again)'
            )
            self._out.publish_status(self.status())
            if self.params.stop_after > 0:
                self.exit_code = EXIT_FALLEN
            return
        if self.params.stop_after > 0 and step * self.period_ns >= self._stop_ns:
            # The last state is published like every other; in lockstep its answer is awaited
            # too, so that every node has answered every state before the driver exits.
            self.publish_state()
            self.last_step = True
            if not self.awaiting:
                self._finish()
            return
        self.publish_state()

    def _finish(self) -> None:
        self._log.info(
            f'finished: sim_time={self.step * self.params.control_period:.3f} s reached '
            f'stop_after; commands {self.counters.summary()}'
        )
        self.exit_code = 0

    def _log_progress(self, step: int) -> None:
        now = time.monotonic()
        sim = (step - self._progress_step) * self.params.control_period
        rtf = sim / max(now - self._progress_wall, 1e-9)
        self._progress_wall, self._progress_step = now, step
        t = self.timing.summary()
        self._log.info(
            f'sim_time={step * self.params.control_period:.3f} rtf={rtf:.2f} '
            f'commands {self.counters.summary()} ticks {t["tick_rate_hz"]} Hz '
            f'stale={t["stale_ticks"]} of {t["judged_ticks"]} (late {t["stale_late"]}, missing '
            f'{t["stale_missing"]}) latency p50 {t["latency_p50_ms"]} ms '
            f'p99 {t["latency_p99_ms"]} ms plant step p50 {t["plant_step_p50_ms"]} ms '
            f'p99 {t["plant_step_p99_ms"]} ms'
        )

    def publish_state(self, await_answer: bool = True) -> None:
        """Publish the current state; in lockstep, then await the command that answers it."""
        self._published_wall_ns = time.time_ns()
        self.timing.published(self._published_wall_ns)
        self._out.publish_state(self.step * self.period_ns, self.state)
        self._published_at = time.monotonic()
        self.awaiting = await_answer and self.params.mode == 'lockstep'
        if self.awaiting or self.params.mode == 'realtime':
            # While the controllers compute the answer: off the path from the next tick's start
            # to its state, the time an answer has.
            self.plant.prepare_step()

    def status(self) -> DriverStatus:
        """The robot's state and the counters, for ``/diagnostics``."""
        step = self.step
        values = {
            'sim_time': f'{step * self.params.control_period:.3f}',
            'mode': self.params.mode,
            'started': str(self.started).lower(),
            **{f'commands_{v.name.lower()}': str(n) for v, n in self.counters.by_verdict.items()},
            'commands_unexpected': str(self.counters.unexpected),
            'watchdog_tripped': str(self.watchdog_tripped).lower(),
            **self.timing.summary(),
        }
        return DriverStatus(step * self.period_ns, self.fallen, values)

    # ---- reset --------------------------------------------------------------------------------
    def reset(self) -> str:
        """A fresh plant in the initial stance, published as the next step; returns a summary."""
        self.offset += self.state.step + 1
        self.state = self.plant.reset()
        self.fallen = False
        self._rt_command, self._command_ns = np.zeros(len(self.limits)), 0
        self.limiter.reset()
        self._log.info(f'reset: initial stance restored at step {self.step}')
        if self.started and self.exit_code is None:
            self.publish_state()
        return f'initial stance restored; next state is step {self.step}'
