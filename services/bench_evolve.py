"""``swarmevo bench evolve``: evaluations per second in process and on Ray, dispatch efficiency, and the
cost of the ES itself.

The generation measured is the first stage of the small preset (exploration: λ = 30, 2 episodes of 1500
steps). Dispatch efficiency is the sum of the seconds tasks spent computing divided by wall seconds ×
workers; 1.0 would mean no time lost to scheduling, transfer or idle workers.
"""

from __future__ import annotations

import os
import statistics
import time

import numpy as np

from services import es
from services.evaluators import LocalEvaluator, RayEvaluator, connect_ray
from services.experiment import ExperimentSpec, training_seeds
from services.pipeline import eval_spec, genome_length
from worker.sim.config import WorldConfig


def _small_generation(lam: int | None = None):
    spec = ExperimentSpec.make("composite", "F2", "small", 0)
    plan = spec.stages()[0]
    params = es.ESParams(plan.budget.mu, lam or plan.budget.lam, genome_length(plan.stage))
    state = es.init(params, np.random.default_rng(0))
    offspring = es.ask(state, params, np.random.default_rng(1))
    return offspring.genomes, eval_spec(plan, {}, WorldConfig()), training_seeds(0, plan, 0)


def es_overhead_ms(lam: int = 400, n: int = 883, repeats: int = 20, drawn_ahead: bool = False) -> float:
    """Median ms of one ask + tell. ``drawn_ahead``: with the random numbers already drawn, as the stage
    loop has them (it draws generation g+1's while generation g is evaluated); else drawing included."""
    params = es.ESParams(min(60, lam), lam, n)
    rng = np.random.default_rng(0)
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


def bench_evolve(workers: int | None = None, local_candidates: int = 6) -> dict:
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
    import ray

    ray.shutdown()
    return {
        "benchmark": "evolve",
        "generation": f"small preset, exploration: {len(genomes)} candidates × {len(seeds)} episodes × {spec.steps} steps",
        "local_evals_per_second": round(local_candidates / local_wall, 3),
        "ray_workers": workers,
        "ray_evals_per_second": round(len(genomes) / ray_wall, 3),
        "ray_wall_seconds": round(ray_wall, 3),
        "dispatch_efficiency": round(ray_ev.compute_seconds / (ray_wall * workers), 3),
        "es_ask_tell_ms_lambda400_n883": round(es_overhead_ms(), 3),
        "es_ask_tell_ms_lambda400_n883_drawn_ahead": round(es_overhead_ms(drawn_ahead=True), 3),
    }
