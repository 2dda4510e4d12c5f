import numpy as np
import pytest

from services.run.evaluators import LocalEvaluator, RayEvaluator
from services.run.experiment import ExperimentSpec, training_seeds
from services.run.pipeline import eval_spec, genome_length
from worker.controllers.artefact import elman_artefact
from worker.sim.config import WorldConfig


def _generation(stage="transportation"):
    spec = ExperimentSpec.make("composite", "F2", "smoke", 5, {"lam": 6, "steps_subtask": 150})
    plan = next(p for p in spec.stages() if p.stage == stage)
    frozen = {"exploration": elman_artefact("exploration", np.random.default_rng(1).uniform(-1, 1, 232), 0.05)}
    genomes = np.random.default_rng(2).uniform(-1, 1, (6, genome_length(stage)))
    return genomes, eval_spec(plan, frozen, WorldConfig()), training_seeds(5, plan, 0)


@pytest.mark.ray
def test_local_ray_one_worker_and_ray_two_workers_give_bit_identical_fitness(local_ray):
    genomes, spec, seeds = _generation()
    local = LocalEvaluator().evaluate_batch(genomes, spec, seeds)
    local_ray(1)
    one = RayEvaluator(1).evaluate_batch(genomes, spec, seeds)
    local_ray(2)
    two_ev = RayEvaluator(2)
    two = two_ev.evaluate_batch(genomes, spec, seeds)
    # one task per episode instead of per candidate: the cut changes nothing either
    split = RayEvaluator(2, episodes_per_task=1).evaluate_batch(genomes, spec, np.tile(seeds, 3))
    whole = LocalEvaluator().evaluate_batch(genomes, spec, np.tile(seeds, 3))
    for a, b, c in zip(local, one, two):
        assert a.fitness == b.fitness == c.fitness
        assert a.episodes == b.episodes == c.episodes
    for a, b in zip(whole, split):
        assert len(a.episodes) == 3 * len(seeds)
        assert a.fitness == b.fitness and a.episode_fitness == b.episode_fitness and a.episodes == b.episodes
    assert len({p.rsplit(":", 1)[1] for p in two_ev.placements}) == 2  # both worker processes computed


@pytest.mark.ray
def test_a_failing_evaluation_comes_back_failed_not_raised(local_ray):
    local_ray(2)
    genomes, spec, seeds = _generation()
    bad = genomes[:, :10]  # wrong genome length: the worker raises
    results = RayEvaluator(2).evaluate_batch(bad, spec, seeds)
    assert all(np.isnan(r.fitness) and "genes" in r.error for r in results)


def test_chunks_grow_when_episodes_are_short():
    import threading

    ev = RayEvaluator.__new__(RayEvaluator)
    ev.workers, ev.chunk_seconds, ev.episodes_per_task = 2, 0.25, None
    ev._lock, ev._active = threading.Lock(), 0
    _, spec, _ = _generation()
    assert ev.chunk_size(100, spec, 1) > 1
    long_spec = type(spec)(spec.stage, spec.fitness, 6000, spec.world, spec.frozen)
    assert ev.chunk_size(100, long_spec, 5) == 1
    assert ev.chunk_size(3, spec, 1) <= 2


@pytest.mark.ray
def test_an_evaluation_past_its_timeout_is_retried_then_failed(local_ray):
    local_ray(2)
    genomes, spec, seeds = _generation()
    slow = type(spec)(spec.stage, spec.fitness, 20_000, spec.world, spec.frozen)  # seconds per candidate
    ev = RayEvaluator(2, max_attempts=2, task_timeout=0.5)
    results = ev.evaluate_batch(genomes[:2], slow, seeds)
    assert all(np.isnan(r.fitness) and "timed out" in r.error for r in results)


@pytest.mark.ray
def test_concurrent_batches_share_the_workers(local_ray):
    import threading
    import time

    local_ray(2)
    genomes, short, seeds = _generation()
    spec = type(short)(short.stage, short.fitness, 3000, short.world, short.frozen)  # one candidate per task
    ev = RayEvaluator(2)
    ev.evaluate_batch(genomes[:2], short, seeds)  # warm both workers
    big = np.vstack([genomes] * 3)  # 18 candidates
    done = {}
    t0 = time.monotonic()

    def batch(name, g):
        ev.evaluate_batch(g, spec, seeds)
        done[name] = time.monotonic() - t0

    first = threading.Thread(target=batch, args=("big", big))
    second = threading.Thread(target=batch, args=("small", genomes))
    first.start()
    time.sleep(0.2)
    second.start()
    first.join()
    second.join()
    # Fair sharing: the small batch, submitted later, does not wait for the whole big one.
    assert done["small"] < 0.8 * done["big"], done
