"""The batch runner on MuJoCo beside the batch on PyBullet, and each engine's bare stepping.

The batch rate is bench_batch's: sim seconds of the paper's 10 s reach (5 kg Fuzzy-PI,
``mass_fuzzy_pi``) per CPU second of the thread that runs it, world building included, warm (the
settled stance restored from the settle cache, as every run after the first of a key). The
same case, the same control step, on ``engine: pybullet`` and ``engine: mujoco``.

Bare stepping: each engine's own step of the same settled model (the 5 kg case's world), no
servo torques and no read-out, over 0.3 s windows right after the settle: PyBullet's
``stepSimulation``, MuJoCo's ``mj_step``. The runs of both engines alternate and the medians are
reported, so that the machine's load weighs on both alike. The issue's goal: the MuJoCo batch
at least 3x the PyBullet batch.

Bare stepping of the same motion: a standing robot is not the work the batch asks of an engine
(the solvers exit early on a still robot; when the arm moves they iterate longer). So each
engine also steps its settled model under the torques the batch run applied, physics step by
physics step (recorded once from the plant's Python loop, which is the batch's bit for bit), with
nothing else: PyBullet's ``setJointMotorControlArray`` and ``stepSimulation``, MuJoCo's
``qfrc_applied`` and ``mj_step``. That replay ends in the batch run's final joint state exactly
(checked), so it is the engine's own share of the run; the batch's rate over it is the part of
the batch the engine is.
"""

from __future__ import annotations

import statistics
import time
from contextlib import closing

import mujoco
import numpy as np
import pybullet as pb
from fuzzypi_experiments import batch
from fuzzypi_experiments.experiment import experiment_cases
from fuzzypi_sim.config import WorldConfig
from fuzzypi_sim.mujoco_world import MujocoWorld
from fuzzypi_sim.plants import humanoid_world
from fuzzypi_sim.settle_cache import SettleCache

from benchmarks.common import BenchResult

CASE = 'mass_fuzzy_pi'
DURATION = 10.0  # [s] the reach
BARE_WINDOW = 0.3  # [s] of bare stepping per sample
ROUNDS = 3
ENGINES = ('pybullet', 'mujoco')


def _case():
    return next(c for c in experiment_cases()[0] if c.name == CASE)


def _bare_rate(world, engine: str) -> float:
    """Bare stepping from the settled stance, sim s per CPU s."""
    world.reset()
    steps = round(BARE_WINDOW / world.config.physics_step)
    c0 = time.thread_time()
    if engine == 'pybullet':
        c = world.client
        for _ in range(steps):
            pb.stepSimulation(physicsClientId=c)
    else:
        m, d = world.model, world.data
        for _ in range(steps):
            mujoco.mj_step(m, d)
    return BARE_WINDOW / (time.thread_time() - c0)


def _recorded_torques(world, commands: np.ndarray) -> tuple[list, np.ndarray]:
    """The torques of every physics step when ``world`` (compiled=False for MuJoCo) follows the
    batch run's ``commands``; and the joints' true positions at the end."""
    taus: list[np.ndarray] = []
    physics_step = world._physics_step

    def recorded(cmd):
        physics_step(cmd)
        taus.append(world._tau)

    world.reset()
    world._physics_step = recorded
    try:
        for cmd in commands:
            state = world.step(cmd)
    finally:
        del world._physics_step
    return taus, state.true_positions


def _replay_rate(world, engine: str, taus: list, final: np.ndarray) -> float:
    """Bare stepping under the recorded torques from the settled stance, sim s per CPU s."""
    world.reset()
    if engine == 'pybullet':
        c, body, joints = world.client, world.body, world._movable
        forces = [t.tolist() for t in taus]
        c0 = time.thread_time()
        for f in forces:
            pb.setJointMotorControlArray(
                body, joints, pb.TORQUE_CONTROL, forces=f, physicsClientId=c
            )
            pb.stepSimulation(physicsClientId=c)
        cpu = time.thread_time() - c0
        q = np.array([s[0] for s in pb.getJointStates(body, joints, physicsClientId=c)])
    else:
        m, d, dof = world.model, world.data, world._dof
        qfrc = np.zeros((len(taus), m.nv))
        qfrc[:, dof] = np.array(taus)
        applied = d.qfrc_applied
        c0 = time.thread_time()
        for f in qfrc:
            applied[:] = f
            mujoco.mj_step(m, d)
        cpu = time.thread_time() - c0
        q = d.qpos[world._qpos].copy()
    if not np.array_equal(q, final):
        raise RuntimeError(f'{engine}: the replayed torques did not give the batch run again')
    return len(taus) * world.config.physics_step / cpu


def _python_loop(config: WorldConfig, cache: SettleCache):
    """The plant of ``config`` with its physics steps in Python (where they can be recorded)."""
    if config.engine == 'mujoco':
        return MujocoWorld(config, cache, compiled=False)
    return humanoid_world(config, cache)


def _batch_rate(case, engine: str, cache: SettleCache) -> float:
    """One warm batch run of the reach on ``engine``: sim s per CPU s."""
    c0 = time.thread_time()
    batch.simulate_case(case, DURATION, settle_cache=cache, engine=engine)
    return DURATION / (time.thread_time() - c0)


def run() -> list[BenchResult]:
    case = _case()
    kinds = ('batch', 'bare', 'replay')
    rates: dict[str, dict[str, list[float]]] = {e: {k: [] for k in kinds} for e in ENGINES}
    with SettleCache() as cache:
        worlds, recorded = {}, {}
        for engine in ENGINES:
            sim, _, _ = batch.case_parameters(case, engine=engine)
            config = WorldConfig.from_parameters(sim)
            worlds[engine] = humanoid_world(config, cache)
            run = batch.simulate_case(case, DURATION, settle_cache=cache, engine=engine)
            with closing(_python_loop(config, cache)) as oracle:
                recorded[engine] = _recorded_torques(oracle, run.plant.commands[:-1])
        with closing(worlds['pybullet']), closing(worlds['mujoco']):
            for _ in range(ROUNDS):
                for engine in ENGINES:
                    world = worlds[engine]
                    rates[engine]['bare'].append(_bare_rate(world, engine))
                    rates[engine]['replay'].append(_replay_rate(world, engine, *recorded[engine]))
                    rates[engine]['batch'].append(_batch_rate(case, engine, cache))

    def median(engine: str, kind: str) -> float:
        return statistics.median(rates[engine][kind])

    batch_pb, batch_mj = median('pybullet', 'batch'), median('mujoco', 'batch')
    bare_pb, bare_mj = median('pybullet', 'bare'), median('mujoco', 'bare')
    replays = [
        BenchResult(
            f'engines: {engine} batch against its own stepping of the same motion',
            median(engine, 'batch'),
            'x real time',
            peer="bare stepping under the run's recorded torques",
            peer_value=median(engine, 'replay'),
            note=(
                f'the replay at {median(engine, "replay") / median(engine, "bare"):.1%} of the '
                'standing bare rate'
            ),
        )
        for engine in ENGINES
    ]
    return [
        BenchResult(
            'engines: MuJoCo batch, 10 s reach per CPU s, warm',
            batch_mj,
            'x real time',
            peer='the same batch on PyBullet',
            peer_value=batch_pb,
            goal='ratio >= 3',
            note=(
                f'share of the bare rate: MuJoCo {batch_mj / bare_mj:.1%}, PyBullet '
                f'{batch_pb / bare_pb:.1%}'
            ),
        ),
        BenchResult(
            'engines: bare mj_step, same model, per CPU s',
            bare_mj,
            'x real time',
            peer='bare stepSimulation, same model',
            peer_value=bare_pb,
        ),
        *replays,
    ]


if __name__ == '__main__':
    for r in run():
        print(r, r.ratio)
