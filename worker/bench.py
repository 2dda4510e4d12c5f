"""``swarmevo bench sim``: the cost of one world step, against bare ``Space.step`` on the same world.

The paper world (30 robots, or ``robots``) driven by random Elman networks of SingleB size (20-20-3).
Each repetition runs a full episode twice over identical states (the episode is deterministic): once
as an evaluation runs it (``episode_loop.run_program``: the controller and the world in one compiled loop, which Python
enters only for body events and coverage samples), timing nothing but the whole episode; once a
step at a time, each step part by part, with a timer around each (the controller, the compiled
sensors-and-accounting pass, the drive pass, the body reads, writes and contacts, and pymunk's own
``Space.step``). The two runs go in two worlds built alike and take turns in tenths of the episode, so
that both meet the same stretch of a shared host. The ratio is the whole step of the first run over the
``Space.step`` of the second; the parts say where a regression is.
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
from worker.episode_loop import run_program
from worker.heap import settle
from worker.names import Experiment
from worker.seeding import generator
from worker.sim import kernels
from worker.sim.config import WorldConfig
from worker.sim.world import World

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
    """The step taken part by part (``World.fused`` off), a timer around each part, while the block runs."""
    names = {
        "drive": "drive_and_gripper",
        "apply_grip": "drive_and_gripper",
        "account": "sensors_and_accounting",
        "write_controls": "body_io",
        "read_poses": "body_io",
        "contacts_begun": "body_io",
    }
    saved = {name: getattr(kernels, name) for name in names}
    for name, part in names.items():
        setattr(kernels, name, timers.wrap(part, saved[name]))
    controller.act = timers.wrap("controller", controller.act)  # type: ignore[method-assign]
    world.space.step = timers.wrap("physics", world.space.step)  # type: ignore[method-assign]
    world.fused = False
    try:
        yield
    finally:
        world.fused = True
        for name, fn in saved.items():
            setattr(kernels, name, fn)
        del controller.act  # back to the classes' methods: a second wrapping would time a part twice
        del world.space.step


class _Stream:
    """A world's episodes as a stream of slices, so that two runs can take turns: a slice continues the
    episode where the last one stopped (``episode_loop.run_program`` continues it bit for bit), and the
    next episode, with the next seed, begins when one ends. Only the steps are timed, not the resets. With
    ``timers`` the steps are taken part by part, each part's time added to them."""

    def __init__(
        self, world: World, controller: SingleController, steps: int, seed: int, timers: _Timers | None = None
    ) -> None:
        self.world, self.controller, self.steps, self.seed, self.timers = world, controller, steps, seed, timers
        self.left = 0
        self.obs = None

    def run(self, n: int) -> float:
        """Seconds spent in the next ``n`` steps."""
        spent = 0.0
        while n > 0:
            if self.left == 0:
                self.obs = self.world.reset(self.seed)
                self.controller.reset()
                self.seed += 1
                self.left = self.steps
            k = min(n, self.left)
            if self.timers is None:
                t0 = time.perf_counter()
                run_program(self.world, self.controller.program, k)
                spent += time.perf_counter() - t0
            else:
                with _instrumented(self.world, self.controller, self.timers):
                    t0 = time.perf_counter()
                    for _ in range(k):
                        wheels, gripper, subtask = self.controller.act(self.obs)
                        self.obs = self.world.step(wheels, gripper, subtask)
                    spent += time.perf_counter() - t0
            self.left -= k
            n -= k
        return spent


def _take_turns(streams: list[_Stream], totals: list[int], slices: int) -> list[float]:
    """Run ``totals[k]`` steps of each stream, each cut into ``slices`` near-equal slices, the streams taking
    turns slice by slice (the order reversed every other slice); returns each stream's seconds."""
    spent = [0.0] * len(streams)
    for i in range(slices):
        order = range(len(streams)) if i % 2 == 0 else reversed(range(len(streams)))
        for k in order:
            spent[k] += streams[k].run(totals[k] * (i + 1) // slices - totals[k] * i // slices)
    return spent


SLICES = 10
"""``bench sim`` cuts each episode into this many slices, its two runs taking turns slice by slice."""

ARENAS = ("same", "scaled")
"""``same``: every swarm in the paper's 60 × 40 m arena, so density grows with the swarm; ``scaled``: the arena,
the field's resources and packages grow with the swarm (40 m of height, 10 resources and 5 packages per 30
robots), so every robot has the neighbourhood it has in the paper world and only the swarm size changes."""


def bench_world(robots: int = 30, arena: str = "same") -> WorldConfig:
    """The bench's world for ``robots`` robots in the ``arena`` (one of ``ARENAS``)."""
    if robots < 1:
        raise ValueError(f"robots must be at least 1, got {robots}")
    if arena not in ARENAS:
        raise ValueError(f"arena must be one of {', '.join(ARENAS)}, got {arena!r}")
    if arena == "same":
        return WorldConfig(n_robots=robots)
    base = WorldConfig()
    k = robots / base.n_robots
    height = base.arena_height * k
    return WorldConfig(
        n_robots=robots,
        arena_height=height,
        nest_center=(base.nest_center[0], height / 2),
        decomp_center=(base.decomp_center[0], height / 2),
        resource_y=(base.resource_y[0], height - (base.arena_height - base.resource_y[1])),
        package_y=(base.package_y[0], height - (base.arena_height - base.package_y[1])),
        n_resources=max(1, round(base.n_resources * k)),
        n_packages=max(1, round(base.n_packages * k)),
        placement_attempts=max(base.placement_attempts, round(base.placement_attempts * k)),
    )


def _warmed(robots: int, arena: str, seed: int, steps: int) -> tuple[WorldConfig, World, SingleController]:
    """The bench's world and its random SingleB-sized controller, with the kernels of both ways compiled
    (or loaded) outside the timing: a whole first episode, as the first timed one (the same seed), because
    some kernels compile only at the first grip or body event."""
    config = bench_world(robots, arena)
    world = World(config)
    genome = generator(seed, 99).uniform(-1.0, 1.0, 883)
    controller = SingleController(elman_artefact(Experiment.SINGLE_B, genome, 0.05), config.n_robots)
    _Stream(world, controller, steps, seed).run(steps)
    _Stream(world, controller, steps, seed, _Timers()).run(steps)
    return config, world, controller


def bench_sim(repetitions: int = 5, steps: int = 3000, seed: int = 0, robots: int = 30, arena: str = "same") -> dict:
    if repetitions < 1 or steps < 1:
        raise ValueError("repetitions and steps must be at least 1")
    config, world, controller = _warmed(robots, arena, seed, steps)
    _, twin, twin_controller = _warmed(robots, arena, seed, steps)  # the part-by-part run's own world
    settle()  # as a worker does after its first evaluation
    full, bare, parts = [], [], {p: [] for p in PARTS}
    slices = min(SLICES, steps)
    for rep in range(repetitions):
        timers = _Timers()
        fused = _Stream(world, controller, steps, seed + rep)
        in_parts = _Stream(twin, twin_controller, steps, seed + rep, timers)
        spent, _ = _take_turns([fused, in_parts], [steps, steps], slices)  # the parts' times are in timers
        full.append(spent / steps * 1e6)
        for p in PARTS:
            parts[p].append(timers.spent[p] / steps * 1e6)
        bare.append(parts["physics"][-1])
    full_median = statistics.median(full)
    bare_median = statistics.median(bare)
    return {
        "benchmark": "sim",
        "robots": config.n_robots,
        "arena": f"{arena}: {config.arena_width:g} × {config.arena_height:g} m, {config.n_resources} resources, "
        f"{config.n_packages} packages",
        "controller": "random single-b Elman 20-20-3",
        "steps": steps,
        "repetitions": repetitions,
        "us_per_step_median": round(full_median, 2),
        "us_space_step_median": round(bare_median, 2),
        # each repetition's two runs took turns on the host, so the ratio is taken within a repetition
        "ratio": round(statistics.median(f / b for f, b in zip(full, bare)), 3),
        "us_parts_median": {p: round(statistics.median(v), 2) for p, v in parts.items()},
        "us_per_step_runs": [round(v, 2) for v in full],
        "us_space_step_runs": [round(v, 2) for v in bare],
        "python": platform.python_version(),
        "pymunk": pymunk.version,
        "numpy": np.__version__,
    }


def bench_scaling(
    sizes: tuple[int, ...] = (30, 300), arena: str = "scaled", rounds: int = 5, steps: int = 3000, seed: int = 0
) -> dict:
    """How the step grows with the swarm, measured so that a drifting host cannot tilt it.

    Every size gets its own world in this one process. In a round the largest swarm runs one episode and
    a smaller one as many as take about as long (largest / size, rounded), all cut into the same number
    of slices that take about the same time (a tenth of a second for 30 and 300 robots), and the sizes
    take turns slice by slice (the order reversed every other slice): the sizes of a round so meet the
    same host, to within a slice. Each round is run twice, as an evaluation runs it (``episode_loop.run_program``) and
    part by part (bare ``Space.step`` and the other parts). The growth is the median over the rounds of
    each round's ratio to the first size, for the whole step, for bare ``Space.step`` (Chipmunk's own
    growth, the floor for the whole step's) and for each part."""
    if rounds < 1 or steps < 1:
        raise ValueError("rounds and steps must be at least 1")
    if len(sizes) < 2 or len(set(sizes)) != len(sizes):
        raise ValueError(f"give at least two different swarm sizes, got {list(sizes)}")
    if min(sizes) < 1:
        raise ValueError(f"swarm sizes must be at least 1, got {list(sizes)}")
    runs = [_warmed(robots, arena, seed, steps)[1:] for robots in sizes]
    episodes = [max(1, round(max(sizes) / robots)) for robots in sizes]
    slices = min(max(episodes), steps)
    settle()
    full = [[] for _ in sizes]
    parts = [{p: [] for p in PARTS} for _ in sizes]
    for r in range(rounds):
        first = [seed + r * e for e in episodes]
        streams = [_Stream(w, c, steps, s) for (w, c), s in zip(runs, first)]
        timers = [_Timers() for _ in sizes]
        in_parts = [_Stream(w, c, steps, s, t) for (w, c), s, t in zip(runs, first, timers)]
        totals = [e * steps for e in episodes]
        spent = _take_turns(streams, totals, slices)
        _take_turns(in_parts, totals, slices)  # their parts' times are in their timers
        for k in range(len(sizes)):
            taken = totals[k]
            full[k].append(spent[k] / taken * 1e6)
            for p in PARTS:
                parts[k][p].append(timers[k].spent[p] / taken * 1e6)

    def growth(times: list[list[float]], k: int) -> list[float]:
        return [t / t0 for t, t0 in zip(times[k], times[0])]

    def part_growth(k: int, p: str) -> float:
        return round(statistics.median(growth([parts[i][p] for i in range(len(sizes))], k)), 3)

    return {
        "benchmark": "scaling",
        "arena": arena,
        "controller": "random single-b Elman 20-20-3",
        "steps": steps,
        "rounds": rounds,
        "sizes": [
            {
                "robots": robots,
                "episodes_per_round": episodes[k],
                "us_per_step_median": round(statistics.median(full[k]), 2),
                "us_per_step_min": round(min(full[k]), 2),
                "us_space_step_median": round(statistics.median(parts[k]["physics"]), 2),
                "growth_median": round(statistics.median(growth(full, k)), 3),
                "growth_rounds": [round(g, 3) for g in growth(full, k)],
                "space_step_growth_median": part_growth(k, "physics"),
                "us_parts_median": {p: round(statistics.median(parts[k][p]), 2) for p in PARTS},
                "parts_growth_median": {p: part_growth(k, p) for p in PARTS},
            }
            for k, robots in enumerate(sizes)
        ],
    }
