"""``swarmevo bench evolve``: evaluations per second in process and on Ray, dispatch efficiency, and the
cost of the ES itself.

The generations measured are the first stage of the small preset (exploration: λ = 30, 2 episodes of 1500
steps) and its allocation stage (λ = 50, 2 episodes of 6000 steps, over random leaves). Dispatch
efficiency is the sum of the seconds tasks spent computing divided by wall seconds × workers; 1.0 would
mean no time lost to scheduling, transfer or idle workers. For the allocation stage the loss is split
into the workers' idle time at the generation's end (the barrier) and the rest.
"""

from __future__ import annotations

import os
import statistics
import time
from dataclasses import replace

from services import es
from services.run.evaluators import LocalEvaluator, RayEvaluator, connect_ray
from services.run.experiment import ExperimentSpec, training_seeds
from services.run.pipeline import eval_spec, genome_length
from worker.controllers.artefact import elman_artefact
from worker.names import Experiment, FinalFitness, PresetName, Stage
from worker.seeding import generator
from worker.sim.config import WorldConfig


def _small_generation(lam: int | None = None, stage: str = Stage.EXPLORATION, steps: int | None = None):
    """A first generation of ``stage`` at the small preset; the allocation stage over random leaves."""
    spec = ExperimentSpec.make(Experiment.COMPOSITE, FinalFitness.F2, PresetName.SMALL, 0)
    plan = next(p for p in spec.stages() if p.stage == stage)
    if steps is not None:
        plan = replace(plan, steps=steps)
    params = es.ESParams(plan.budget.mu, lam or plan.budget.lam, genome_length(plan.stage))
    state = es.init(params, generator(0))
    offspring = es.ask(state, params, generator(1))
    rng = generator(2)
    frozen = {name: elman_artefact(name, rng.uniform(-1, 1, genome_length(name)), 0.05) for name in plan.needs}
    return offspring.genomes, eval_spec(plan, frozen, WorldConfig()), training_seeds(0, plan, 0)


def dispatch_efficiency(
    workers: int, stage: str = Stage.ALLOCATION, lam: int | None = None, steps: int | None = None
) -> dict:
    """One generation of ``stage`` on a local Ray of ``workers`` (warmed first), and where the time that
    was not computing went: idle at the generation's end (workers done before the last task) or the rest
    (dispatch, argument and result transfer between tasks)."""
    genomes, spec, seeds = _small_generation(lam, stage, steps)
    connect_ray(workers)
    ray_ev = RayEvaluator(workers)
    ray_ev.evaluate_batch(genomes[:workers], spec, seeds[:1])  # start and warm every worker
    ray_ev.compute_seconds, ray_ev.busy, ray_ev.last_end = 0.0, {}, {}
    plan = ray_ev.task_plan(len(genomes), spec, len(seeds))
    t0 = time.perf_counter()
    ray_ev.evaluate_batch(genomes, spec, seeds)
    wall = time.perf_counter() - t0
    end = time.time()
    import ray

    ray.shutdown()
    capacity = wall * workers
    barrier = sum(max(0.0, end - t) for t in ray_ev.last_end.values()) + (workers - len(ray_ev.last_end)) * wall
    return {
        "generation": f"small preset, {stage}: {len(genomes)} candidates × {len(seeds)} episodes × {spec.steps} steps",
        "tasks": plan.tasks,
        "cut": plan.describe(),
        "wall_seconds": round(wall, 3),
        "dispatch_efficiency": round(ray_ev.compute_seconds / capacity, 4),
        "lost_idle_at_generation_end": round(barrier / capacity, 4),
        "lost_dispatch_and_transfer": round(max(0.0, capacity - ray_ev.compute_seconds - barrier) / capacity, 4),
    }


def es_overhead_ms(lam: int = 400, n: int = 883, repeats: int = 20, drawn_ahead: bool = False) -> float:
    """Median ms of one ask + tell. ``drawn_ahead``: with the random numbers already drawn, as the stage
    loop has them (it draws generation g+1's while generation g is evaluated); else drawing included."""
    params = es.ESParams(min(60, lam), lam, n)
    rng = generator(0)
    state = es.init(params, rng)
    times = []
    for _ in range(repeats):
        source = es.draw(params, rng) if drawn_ahead else rng
        fitness = rng.normal(size=lam)
        t0 = time.perf_counter()
        off = es.ask(state, params, source)
        state = es.tell(state, params, off, fitness)
        times.append(time.perf_counter() - t0)
    return statistics.median(times) * 1e3


def bench_evolve(
    workers: int | None = None,
    local_candidates: int = 6,
    allocation_lam: int | None = None,
    allocation_steps: int | None = None,
) -> dict:
    workers = workers or os.cpu_count() or 1
    genomes, spec, seeds = _small_generation()
    local = LocalEvaluator()
    local.evaluate_batch(genomes[:1], spec, seeds[:1])  # compile outside the timing
    t0 = time.perf_counter()
    local.evaluate_batch(genomes[:local_candidates], spec, seeds)
    local_wall = time.perf_counter() - t0

    connect_ray(workers)
    ray_ev = RayEvaluator(workers)
    ray_ev.evaluate_batch(genomes[:workers], spec, seeds[:1])  # start and warm every worker
    ray_ev.compute_seconds = 0.0
    t0 = time.perf_counter()
    ray_ev.evaluate_batch(genomes, spec, seeds)
    ray_wall = time.perf_counter() - t0
    allocation = dispatch_efficiency(workers, Stage.ALLOCATION, lam=allocation_lam, steps=allocation_steps)
    return {
        "benchmark": "evolve",
        "generation": (
            f"small preset, exploration: {len(genomes)} candidates × {len(seeds)} episodes × {spec.steps} steps"
        ),
        "local_evals_per_second": round(local_candidates / local_wall, 3),
        "ray_workers": workers,
        "ray_evals_per_second": round(len(genomes) / ray_wall, 3),
        "ray_wall_seconds": round(ray_wall, 3),
        "dispatch_efficiency": round(ray_ev.compute_seconds / (ray_wall * workers), 3),
        "es_ask_tell_ms_lambda400_n883": round(es_overhead_ms(), 3),
        "es_ask_tell_ms_lambda400_n883_drawn_ahead": round(es_overhead_ms(drawn_ahead=True), 3),
        Stage.ALLOCATION: allocation,
    }
