"""``swarmevo bench sim``: the cost of one world step, against bare ``Space.step`` on the same world.

The paper world with 30 robots driven by random Elman networks of SingleB size (20-20-3). Each repetition
runs a full episode twice over identical states (the episode is deterministic): once timing whole steps
(physics, sensors, controller, accounting), once timing only the ``Space.step`` calls inside it.
"""

from __future__ import annotations

import platform
import statistics
import time

import numpy as np
import pymunk

from worker.controllers.artefact import elman_artefact
from worker.controllers.swarm import SingleController
from worker.seeding import generator
from worker.sim.config import WorldConfig
from worker.sim.world import World


def _episode(world: World, controller: SingleController, seed: int, steps: int, time_physics: bool) -> float:
    obs = world.reset(seed)
    controller.reset()
    spent = 0.0
    if time_physics:
        space_step = world.space.step
        clock = time.perf_counter

        def timed(dt: float) -> None:
            nonlocal spent
            t0 = clock()
            space_step(dt)
            spent += clock() - t0

        world.space.step = timed  # type: ignore[method-assign]
    t0 = time.perf_counter()
    for _ in range(steps):
        wheels, gripper, subtask = controller.act(obs)
        obs = world.step(wheels, gripper, subtask)
    total = time.perf_counter() - t0
    return (spent if time_physics else total) / steps * 1e6


def bench_sim(repetitions: int = 5, steps: int = 3000, seed: int = 0) -> dict:
    if repetitions < 1 or steps < 1:
        raise ValueError("repetitions and steps must be at least 1")
    config = WorldConfig()
    world = World(config)
    rng = generator(seed, 99)
    genome = rng.uniform(-1.0, 1.0, 883)
    controller = SingleController(elman_artefact("single-b", genome, 0.05), config.n_robots)
    _episode(world, controller, seed, 50, False)  # compile the kernels outside the timing
    full, bare = [], []
    for rep in range(repetitions):
        full.append(_episode(world, controller, seed + rep, steps, False))
        bare.append(_episode(world, controller, seed + rep, steps, True))
    full_median = statistics.median(full)
    bare_median = statistics.median(bare)
    return {
        "benchmark": "sim",
        "robots": config.n_robots,
        "controller": "random single-b Elman 20-20-3",
        "steps": steps,
        "repetitions": repetitions,
        "us_per_step_median": round(full_median, 2),
        "us_space_step_median": round(bare_median, 2),
        "ratio": round(full_median / bare_median, 3),
        "us_per_step_runs": [round(v, 2) for v in full],
        "us_space_step_runs": [round(v, 2) for v in bare],
        "python": platform.python_version(),
        "pymunk": pymunk.version,
        "numpy": np.__version__,
    }
