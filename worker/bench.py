"""``swarmevo bench sim``: the cost of one world step, against bare ``Space.step`` on the same world.

The paper world (30 robots, or ``robots``) driven by random Elman networks of SingleB size (20-20-3).
Each repetition runs a full episode twice over identical states (the episode is deterministic): once
timing whole steps and nothing else, once with a timer around each part of the step (the controller,
the compiled sensors-and-accounting pass, the drive pass, the body reads and writes, and the bare
``Space.step``). The ratio is the whole step of the first run over the ``Space.step`` of the second; the
parts say where a regression is.
"""

from __future__ import annotations

import platform
import statistics
import time
from contextlib import contextmanager

import numpy as np
import pymunk

from worker.controllers.artefact import elman_artefact
from worker.controllers.swarm import SingleController
from worker.seeding import generator
from worker.sim import kernels
from worker.sim.batch_io import BodyIO
from worker.sim.config import WorldConfig
from worker.sim.world import World
from worker.names import Experiment

PARTS = ("controller", "sensors_and_accounting", "drive_and_gripper", "body_io", "physics")


class _Timers:
    def __init__(self) -> None:
        self.spent = dict.fromkeys(PARTS, 0.0)

    def wrap(self, part: str, fn):
        clock = time.perf_counter
        spent = self.spent

        def timed(*args):
            t0 = clock()
            out = fn(*args)
            spent[part] += clock() - t0
            return out

        return timed


@contextmanager
def _instrumented(world: World, controller: SingleController, timers: _Timers):
    """Timers around each part of ``World.step``, put in for one episode and taken out after it."""
    saved = (kernels.before_step, kernels.after_step, BodyIO.read, BodyIO.write, BodyIO.arbiters, controller.act)
    kernels.before_step = timers.wrap("drive_and_gripper", saved[0])
    kernels.after_step = timers.wrap("sensors_and_accounting", saved[1])
    BodyIO.read = timers.wrap("body_io", saved[2])
    BodyIO.write = timers.wrap("body_io", saved[3])
    BodyIO.arbiters = timers.wrap("body_io", saved[4])
    controller.act = timers.wrap("controller", saved[5])
    world.space.step = timers.wrap("physics", world.space.step)  # type: ignore[method-assign]
    try:
        yield
    finally:
        kernels.before_step, kernels.after_step = saved[0], saved[1]
        BodyIO.read, BodyIO.write, BodyIO.arbiters = saved[2], saved[3], saved[4]
        del controller.act  # back to the class's method


def _run(world: World, controller: SingleController, obs, steps: int) -> float:
    t0 = time.perf_counter()
    for _ in range(steps):
        wheels, gripper, subtask = controller.act(obs)
        obs = world.step(wheels, gripper, subtask)
    return time.perf_counter() - t0


def _episode(world: World, controller: SingleController, seed: int, steps: int,
             timers: _Timers | None = None) -> float:
    """µs per step of one episode; with ``timers``, each part's time is added to them."""
    obs = world.reset(seed)
    controller.reset()
    if timers is None:
        return _run(world, controller, obs, steps) / steps * 1e6
    with _instrumented(world, controller, timers):
        return _run(world, controller, obs, steps) / steps * 1e6


def bench_sim(repetitions: int = 5, steps: int = 3000, seed: int = 0, robots: int = 30) -> dict:
    if repetitions < 1 or steps < 1:
        raise ValueError("repetitions and steps must be at least 1")
    if robots < 1:
        raise ValueError(f"robots must be at least 1, got {robots}")
    config = WorldConfig(n_robots=robots)
    world = World(config)
    rng = generator(seed, 99)
    genome = rng.uniform(-1.0, 1.0, 883)
    controller = SingleController(elman_artefact(Experiment.SINGLE_B, genome, 0.05), config.n_robots)
    _episode(world, controller, seed, 50)  # compile the kernels outside the timing
    full, bare, parts = [], [], {p: [] for p in PARTS}
    for rep in range(repetitions):
        full.append(_episode(world, controller, seed + rep, steps))
        timers = _Timers()
        _episode(world, controller, seed + rep, steps, timers)
        for p in PARTS:
            parts[p].append(timers.spent[p] / steps * 1e6)
        bare.append(parts["physics"][-1])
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
        "us_parts_median": {p: round(statistics.median(v), 2) for p, v in parts.items()},
        "us_per_step_runs": [round(v, 2) for v in full],
        "us_space_step_runs": [round(v, 2) for v in bare],
        "python": platform.python_version(),
        "pymunk": pymunk.version,
        "numpy": np.__version__,
    }
