"""The ES state's storage codec: a state written and read back is the same state, to the bit."""

import math

import numpy as np

from services import es
from services.run.checkpoint import state_from_row, state_to_row
from worker.seeding import generator


def _same(a: es.ESState, b: es.ESState) -> bool:
    return (
        a.generation == b.generation
        and a.best_generation == b.best_generation
        and np.array_equal(a.parents, b.parents)
        and np.array_equal(a.sigmas, b.sigmas)
        and np.array_equal(a.best_genome, b.best_genome)
        and a.best_sigma == b.best_sigma
        and (a.best_fitness == b.best_fitness or (math.isinf(a.best_fitness) and math.isinf(b.best_fitness)))
    )


def test_a_fresh_state_with_no_finite_best_round_trips():
    params = es.ESParams(mu=3, lam=7, n=11)
    state = es.init(params, generator(5, 1))
    row = state_to_row("mu-lambda", state)
    assert row["strategy"] == "mu-lambda" and isinstance(row["document"], bytes)
    back = state_from_row(row, params, "mu-lambda")
    assert _same(state, back) and back.best_fitness == -math.inf
    assert not back.parents.flags.writeable and back.parents.shape == (3, 11)


def test_a_state_after_generations_round_trips_bit_for_bit():
    params = es.ESParams(mu=4, lam=10, n=9)
    rng = generator(7, 2)
    state = es.init(params, rng)
    for _ in range(3):
        offspring = es.ask(state, params, rng)
        state = es.tell(state, params, offspring, rng.normal(size=params.lam))
    row = state_to_row("mu-lambda", state)
    back = state_from_row(row, params, "mu-lambda")
    assert _same(state, back) and math.isfinite(back.best_fitness)
