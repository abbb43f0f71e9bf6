"""What every benchmark returns, and one way to time a call. Used by scripts/bench.py."""

from __future__ import annotations

import os
import statistics
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

# The project root: FUZZYPI_ROOT (scripts/env.sh), else the checkout this file is in.
ROOT = Path(os.environ.get('FUZZYPI_ROOT', Path(__file__).resolve().parents[1]))
# Test-side helper processes the benchmarks run too (tests/bag_synth.py, tests/bag_counter.py).
TESTS = ROOT / 'tests'


@dataclass(frozen=True)
class BenchResult:
    """One row of `make bench`: our measurement beside a peer measured in the same run.

    ``ratio`` is peer / ours for times (above 1 means we are faster) and ours / peer for rates.
    """

    name: str
    value: float
    unit: str
    peer: str = ''
    peer_value: float | None = None
    goal: str = ''
    note: str = ''

    @property
    def ratio(self) -> float | None:
        if self.peer_value is None or self.value == 0 or self.peer_value == 0:
            return None
        if self.unit.endswith('/s') or self.unit.startswith('x'):
            return self.value / self.peer_value
        return self.peer_value / self.value

    def as_dict(self) -> dict:
        return {**asdict(self), 'ratio': self.ratio}


def median_us(call: Callable[[], object], *, repeat: int = 2000, warmup: int = 50) -> float:
    """Median wall time of one ``call()`` in microseconds (per-call timing, after warm-up)."""
    for _ in range(warmup):
        call()
    samples = []
    for _ in range(repeat):
        t0 = time.perf_counter_ns()
        call()
        samples.append(time.perf_counter_ns() - t0)
    return statistics.median(samples) / 1000.0
