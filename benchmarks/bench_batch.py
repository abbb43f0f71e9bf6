"""The in-process batch runner's speed beside PyBullet's own stepping of the same model.

The batch rate is sim seconds of the paper's 10 s reach (5 kg Fuzzy-PI, the experiment's
``mass_fuzzy_pi``) per second of CPU time of the one thread that runs it ("per core": the
machine's other load does not count; the wall-clock rates are in the note), world building and
settling included: ``simulate_case``
from parameters to the last state. Two figures: a *cold* run (the first of its settle key in the
process: the 4 s settle simulated) and a *warm* one (every later run of that key, e.g. the other
controllers of a scenario: the settled stance restored from the settle cache).

The peer, measured in the same run on the same robot, is bare ``stepSimulation`` of the settled
model with no servo torques and no read-out (0.3 s windows right after the settle, while the
unpowered robot only starts to sag), as in bench_sim. Bare and batch runs alternate and the
medians are reported, so that the machine's load weighs on both alike. The goal is the issue's:
at least 4x real time per core, and at least 63 % of the bare rate.

A breakdown of one warm run (CPU time, thread clock) says where the rest goes: per control step
(stepping, the plant's Python around it, the control step, the runner's loop) and per run
(building: parameters, cores, the world; the series at the end); the cold figure's note gives the
settle's share.
"""

from __future__ import annotations

import statistics
import time

import pybullet as pb
from fuzzypi_experiments import batch
from fuzzypi_experiments.experiment import experiment_cases
from fuzzypi_sim import world as world_module
from fuzzypi_sim.settle_cache import SettleCache
from fuzzypi_sim.world import HumanoidWorld, WorldConfig

from benchmarks.common import BenchResult

CASE = 'mass_fuzzy_pi'
DURATION = 10.0  # [s] the reach
BARE_WINDOW = 0.3  # [s] of bare stepping per sample
ROUNDS = 3


def _case():
    return next(c for c in experiment_cases()[0] if c.name == CASE)


def _rates(seconds: float, wall: float, cpu: float) -> tuple[float, float]:
    """(sim s per CPU s of this thread, sim s per wall s)."""
    return seconds / cpu, seconds / wall


def _bare_rate(world: HumanoidWorld) -> tuple[float, float]:
    """Bare stepSimulation from the settled stance: (per CPU s, per wall s)."""
    world.reset()
    c = world.client
    steps = round(BARE_WINDOW / world.config.physics_step)
    t0, c0 = time.perf_counter(), time.thread_time()
    for _ in range(steps):
        pb.stepSimulation(physicsClientId=c)
    return _rates(BARE_WINDOW, time.perf_counter() - t0, time.thread_time() - c0)


def _batch_rate(case, cache: SettleCache | None) -> tuple[float, float]:
    """One batch run of the reach: (per CPU s, per wall s); cold (it settles) without a
    ``cache``, warm (its stance restored) with one that holds it."""
    t0, c0 = time.perf_counter(), time.thread_time()
    batch.simulate_case(case, DURATION, settle_cache=cache)
    return _rates(DURATION, time.perf_counter() - t0, time.thread_time() - c0)


def run() -> list[BenchResult]:
    case = _case()
    sim, _, _ = batch.case_parameters(case)
    config = WorldConfig.from_parameters(sim)
    bare, cold, warm = [], [], []
    with HumanoidWorld(config) as world, SettleCache() as cache:
        _batch_rate(case, cache)  # imports and first-call costs out of the way; cache filled
        for _ in range(ROUNDS):
            bare.append(_bare_rate(world))
            cold.append(_batch_rate(case, None))
            bare.append(_bare_rate(world))
            warm.append(_batch_rate(case, cache))
        split = _split(case, cache)  # a warm run too: the stance restored, not settled

    def median(samples, i):
        return statistics.median(s[i] for s in samples)

    where = (
        f'per control step, CPU: stepping {split["stepping"]:.0f} us, plant Python '
        f'{split["plant"]:.0f} us, control step {split["control"]:.0f} us, runner '
        f'{split["runner"]:.0f} us; per warm run: building {split["build"]:.0f} ms '
        f'({split["build"] / split["total"]:.1%} of it: parameters, cores, world with the '
        f'settled stance restored), series {split["series"]:.0f} ms'
    )
    settle = DURATION / median(cold, 0) - DURATION / median(warm, 0)  # [CPU s]
    walls = (
        f'wall clock: warm {median(warm, 1):.2f}x, cold {median(cold, 1):.2f}x, bare '
        f'{median(bare, 1):.2f}x real time'
    )

    def against_bare(start: str, samples, **fields) -> BenchResult:
        return BenchResult(
            f'batch: 10 s reach per CPU s, {start}',
            median(samples, 0),
            'x real time',
            peer='bare stepSimulation, same model',
            peer_value=median(bare, 0),
            **fields,
        )

    return [
        against_bare(
            'warm (settle restored)',
            warm,
            goal='>= 4x real time per core; ratio >= 0.63',
            note=f'{where}; {walls}',
        ),
        against_bare(
            'cold (settle simulated)',
            cold,
            note=(
                'the first run of a settle key in a process: the 4 s settle before the reach, '
                f'{settle:.2f} CPU s more than a warm run '
                f'({settle * median(cold, 0) / DURATION:.1%} of a cold one)'
            ),
        ),
    ]


def _split(case, cache: SettleCache) -> dict[str, float]:
    """Where the CPU time of one warm run (``cache`` holds its stance) goes: per control step
    [us] (stepping, the plant's Python, the control step, the runner's loop) and per run [ms]
    (building: parameters, the cores and the world with its settled stance restored; the series
    at the end)."""
    spent = {'stepping': 0.0, 'world': 0.0, 'control': 0.0, 'build': 0.0, 'series': 0.0}

    def timed(key, f):
        def g(*a, **k):
            t = time.thread_time()
            try:
                return f(*a, **k)
            finally:
                spent[key] += time.thread_time() - t

        return g

    originals = (
        (world_module.pb, 'stepSimulation', 'stepping'),
        (world_module.HumanoidWorld, 'step', 'world'),
        (batch.ControlStep, 'step', 'control'),
        (batch, 'case_parameters', 'build'),
        (batch, 'ik_step', 'build'),
        (batch, 'controller_step', 'build'),
        (batch, 'humanoid_world', 'build'),
        (batch, '_series', 'series'),
        (batch, '_plant', 'series'),
    )
    saved = [(obj, name, getattr(obj, name)) for obj, name, _ in originals]
    try:
        for obj, name, key in originals:
            setattr(obj, name, timed(key, getattr(obj, name)))
        t0 = time.thread_time()
        run = batch.simulate_case(case, DURATION, settle_cache=cache)
        total = time.thread_time() - t0
    finally:
        for obj, name, f in saved:
            setattr(obj, name, f)
    steps = len(run.series.t)
    loop = total - spent['world'] - spent['control'] - spent['build'] - spent['series']
    return {
        'stepping': spent['stepping'] / steps * 1e6,
        'plant': (spent['world'] - spent['stepping']) / steps * 1e6,
        'control': spent['control'] / steps * 1e6,
        'runner': loop / steps * 1e6,
        'build': spent['build'] * 1e3,
        'series': spent['series'] * 1e3,
        'total': total * 1e3,
    }


if __name__ == '__main__':
    for r in run():
        print(r, r.ratio)
