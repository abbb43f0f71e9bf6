"""Checking arm velocity commands and the realtime command watchdog (no ROS, no physics).

A command is one velocity per arm joint [rad/s], in the order of the ``arm_joints`` parameter,
exactly what a ros2_control JointGroupVelocityController takes. :func:`check_command` decides
what a driver does with one: apply it, clamp it to the joints' velocity limits, or reject it
(wrong length, NaN or inf, or bytes that are no message: :func:`malformed_command`) and hold the
arm still instead.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np


class Verdict(IntEnum):
    """What happened to one command."""

    OK = 0
    CLAMPED = 1  # some element beyond its joint's velocity limit, clamped to the limit
    WRONG_LENGTH = 2  # rejected: not one value per arm joint
    NON_FINITE = 3  # rejected: NaN or inf in it
    MALFORMED = 4  # rejected: bytes that are no Float64MultiArray

    @property
    def rejected(self) -> bool:
        return self >= Verdict.WRONG_LENGTH


@dataclass(frozen=True)
class CommandCheck:
    """The velocities a driver applies [rad/s] and why (zero when rejected)."""

    velocities: np.ndarray
    verdict: Verdict
    reason: str = ''


def check_command(values: Sequence[float], velocity_limits: Sequence[float]) -> CommandCheck:
    """Validate one arm command against per-joint velocity limits (same order, rad/s).

    Rejected commands give zero velocities, so a lockstep step is still answered and the arm holds.
    """
    limits = np.asarray(velocity_limits, dtype=float)
    n = limits.size
    if len(values) != n:
        return CommandCheck(
            np.zeros(n), Verdict.WRONG_LENGTH, f'{len(values)} values for {n} arm joints'
        )
    q_dot = np.asarray(values, dtype=float)
    if not np.isfinite(q_dot).all():
        bad = [i for i, v in enumerate(q_dot) if not math.isfinite(v)]
        return CommandCheck(np.zeros(n), Verdict.NON_FINITE, f'non-finite values at {bad}')
    clamped = np.minimum(np.maximum(q_dot, -limits), limits)  # np.clip's values, less overhead
    if (clamped != q_dot).any():
        over = [i for i in range(n) if clamped[i] != q_dot[i]]
        return CommandCheck(clamped, Verdict.CLAMPED, f'clamped to velocity limits at {over}')
    return CommandCheck(q_dot, Verdict.OK)


def malformed_command(reason: str, n: int) -> CommandCheck:
    """The check of bytes that did not parse (``reason``) for an arm of ``n`` joints."""
    return CommandCheck(np.zeros(n), Verdict.MALFORMED, f'malformed message: {reason}')


@dataclass
class CommandCounters:
    """Counts of commands by verdict, plus commands that came when none was expected."""

    by_verdict: dict[Verdict, int] = field(default_factory=lambda: dict.fromkeys(Verdict, 0))
    unexpected: int = 0

    def count(self, verdict: Verdict) -> None:
        self.by_verdict[verdict] += 1

    @property
    def rejected(self) -> int:
        return sum(n for v, n in self.by_verdict.items() if v.rejected)

    def summary(self) -> str:
        parts = [f'{v.name.lower()}={n}' for v, n in self.by_verdict.items()]
        return ' '.join([*parts, f'unexpected={self.unexpected}'])


class CommandWatchdog:
    """Zero the arm when commands stop: expired when the last command *arrived* more than
    ``timeout`` seconds ago on the caller's clock (never a header stamp). ``timeout`` 0 disables it.
    """

    def __init__(self, timeout: float) -> None:
        if not math.isfinite(timeout) or timeout < 0:
            raise ValueError(f'command watchdog timeout must be >= 0 (0 disables), got {timeout}')
        self.timeout = timeout
        self._last: float | None = None

    def feed(self, now: float) -> None:
        self._last = now

    @property
    def fed(self) -> bool:
        """Whether any command arrived yet."""
        return self._last is not None

    def expired(self, now: float) -> bool:
        if self.timeout == 0:
            return False
        return self._last is None or now - self._last > self.timeout
