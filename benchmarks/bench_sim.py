"""The simulator's cost: one physics step with the servos, one control period with state readout,
one control period with state readout and publishing, and sim seconds per wall second in process.

The peer, measured in the same run on the same robot from the same settled stance, is PyBullet
alone: a bare ``stepSimulation`` with no servo torques, no mass matrix and no readout (timed over
the first 0.3 s, while the unpowered robot only starts to sag). The ratio is what
our servo model and readout cost on top of the physics engine itself.
"""

from __future__ import annotations

import time

import numpy as np
import pybullet as pb
from fuzzypi_sim.world import HumanoidWorld, WorldConfig

from benchmarks.common import ROOT, BenchResult, median_us


def _sim_rate(world: HumanoidWorld, seconds: float) -> float:
    steps = round(seconds / world.config.control_period)
    zero = np.zeros(7)
    t0 = time.perf_counter()
    for _ in range(steps):
        world.step(zero)
    return seconds / (time.perf_counter() - t0)


def _bare_rate(world: HumanoidWorld, seconds: float) -> float:
    steps = round(seconds / world.config.physics_step)
    c = world.client
    t0 = time.perf_counter()
    for _ in range(steps):
        pb.stepSimulation(physicsClientId=c)
    return seconds / (time.perf_counter() - t0)


def _publish_cost(world: HumanoidWorld) -> float | None:
    """Median cost of one control period plus publishing its state on the five topics."""
    try:
        import rclpy
        from fuzzypi_sim.driver import DriverNode
    except ImportError:
        return None
    context = rclpy.Context()
    rclpy.init(
        context=context, args=['--ros-args', '-p', 'mode:=realtime', '-p', 'command_timeout:=0.0']
    )
    node = None
    try:
        # A driver node around an already-built world; realtime mode, but never spun: the timer
        # does not fire, each call below is one step + publish, like the lockstep answer path.
        node = DriverNode('bench_sim_node', lambda _n: world, context=context)
        zero = np.zeros(7)
        return median_us(lambda: node.core.advance(zero), repeat=500, warmup=20)
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown(context=context)


def run() -> list[BenchResult]:
    cfg = WorldConfig(urdf_path=str(ROOT / 'urdf' / 'thor_rd.urdf'), settle_time=1.0)
    results = []
    with HumanoidWorld(cfg) as world:
        zero = np.zeros(7)
        c = world.client
        # Bare steps right after the settled stance, before the unpowered robot sags far.
        bare = median_us(lambda: pb.stepSimulation(physicsClientId=c), repeat=300, warmup=10)
        world.reset()
        physics = median_us(lambda: world._physics_step(zero), repeat=1000)
        results.append(
            BenchResult(
                'sim: one 1 ms physics step with servo torques',
                physics,
                'us',
                peer='bare pybullet stepSimulation, same robot',
                peer_value=bare,
                note='27 joints read, PI/PD torques, 27 torques applied, one stepSimulation',
            )
        )
        world.reset()
        period = median_us(lambda: world.step(zero), repeat=500)
        results.append(
            BenchResult(
                'sim: one 4 ms control period incl. state readout',
                period,
                'us',
                peer='4 bare stepSimulation calls',
                peer_value=4 * bare,
                goal='< 4000 us (faster than real time)',
                note='mass matrix, 4 physics steps, joint/link states, momentum, IMU',
            )
        )
        world.reset()
        rate = _sim_rate(world, 4.0)
        world.reset()
        bare_rate = _bare_rate(world, 0.3)
        results.append(
            BenchResult(
                'sim: sim seconds per wall second, in process',
                rate,
                'x real time',
                peer='bare stepSimulation',
                peer_value=bare_rate,
                goal='> 1',
                note='HumanoidWorld.step with zero arm command, standing',
            )
        )
        world.reset()
        published = _publish_cost(world)
        if published is not None:
            results.append(
                BenchResult(
                    'sim: control period incl. publishing 5 topics',
                    published,
                    'us',
                    peer='control period without publishing',
                    peer_value=period,
                    goal='< 4000 us',
                    note='rclpy messages built and published, no subscriber',
                )
            )
    return results


if __name__ == '__main__':
    for r in run():
        print(r)
