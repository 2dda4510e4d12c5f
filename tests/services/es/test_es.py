import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from services import es


def _gen(seed):
    return np.random.Generator(np.random.PCG64(seed))


params_st = st.builds(es.ESParams, mu=st.integers(1, 6), lam=st.integers(6, 20), n=st.integers(1, 30))


@settings(max_examples=60, deadline=None)
@given(params=params_st, seed=st.integers(0, 2**32), rounds=st.integers(1, 4))
def test_sigma_and_genes_stay_in_bounds(params, seed, rounds):
    rng = _gen(seed)
    state = es.init(params, rng)
    for _ in range(rounds):
        off = es.ask(state, params, rng)
        assert np.all((off.sigmas >= params.sigma_min) & (off.sigmas <= params.sigma_max))
        assert np.all((off.genomes >= -1.0) & (off.genomes <= 1.0))
        state = es.tell(state, params, off, rng.normal(size=params.lam))
    assert np.all((state.parents >= -1) & (state.parents <= 1))


@settings(max_examples=60, deadline=None)
@given(params=params_st, seed=st.integers(0, 2**32))
def test_new_parents_are_exactly_the_best_mu_offspring(params, seed):
    rng = _gen(seed)
    state = es.init(params, rng)
    off = es.ask(state, params, rng)
    fitness = rng.normal(size=params.lam)
    fitness[rng.integers(0, params.lam)] = math.nan  # a failed evaluation
    new = es.tell(state, params, off, fitness)
    ranked = np.where(np.isnan(fitness), -np.inf, fitness)
    best = np.argsort(-ranked, kind="stable")[: params.mu]
    assert np.array_equal(new.parents, off.genomes[best])
    assert np.array_equal(new.sigmas, off.sigmas[best])
    assert new.best_fitness == ranked.max() and new.generation == 1
    failed = int(np.flatnonzero(np.isnan(fitness))[0])
    # (two offspring clipped onto the same corner of a one-gene box are the same genome: no telling them apart)
    unique = sum(np.array_equal(g, off.genomes[failed]) for g in off.genomes) == 1
    if params.lam - 1 >= params.mu and unique:
        assert not any(np.array_equal(p, off.genomes[failed]) for p in new.parents)


@settings(max_examples=30, deadline=None)
@given(params=params_st, seed=st.integers(0, 2**32))
def test_same_seed_same_offspring(params, seed):
    a = es.ask(es.init(params, _gen(seed)), params, _gen(seed + 1))
    b = es.ask(es.init(params, _gen(seed)), params, _gen(seed + 1))
    assert np.array_equal(a.genomes, b.genomes) and np.array_equal(a.sigmas, b.sigmas)


def test_sigma_is_mutated_first_and_the_new_sigma_mutates_x():
    params = es.ESParams(1, 2000, 4)
    centre = np.zeros((1, 4))  # far from the bounds: no clipping
    state = es.ESState(0, centre, np.array([0.05]), centre[0], 0.05, -math.inf, -1)
    off = es.ask(state, params, _gen(1))
    steps = off.genomes / off.sigmas[:, None]
    assert np.std(steps) == pytest.approx(1.0, rel=0.05)
    assert np.std(np.log(off.sigmas / 0.05)) == pytest.approx(params.tau, rel=0.1)


def test_selection_reduces_a_sphere_tenfold():
    params = es.ESParams(5, 30, 10)
    rng = _gen(42)
    state = es.init(params, rng)
    target = np.full(10, 0.3)

    def sphere(x):
        return np.sum((x - target) ** 2, axis=1)

    start = float(np.mean(sphere(state.parents)))
    for _ in range(150):
        off = es.ask(state, params, rng)
        state = es.tell(state, params, off, -sphere(off.genomes))
    assert float(np.mean(sphere(state.parents))) < start / 10


def test_resume_from_a_state_draws_what_an_uninterrupted_run_draws():
    params = es.ESParams(3, 8, 5)

    def run(split):
        state = es.init(params, _gen(0))
        for g in range(6):
            if g == split:
                state = es.ESState(**{f: getattr(state, f) for f in state.__dataclass_fields__})
            off = es.ask(state, params, _gen(100 + g))
            state = es.tell(state, params, off, -np.sum(off.genomes**2, axis=1))
        return state

    assert run(-1) == run(3)


def test_bad_params_are_refused():
    with pytest.raises(ValueError, match="lam"):
        es.ESParams(10, 5, 3)
    with pytest.raises(ValueError, match="mu"):
        es.ESParams(0, 5, 3)
    state = es.init(es.ESParams(2, 4, 3), _gen(0))
    with pytest.raises(ValueError, match="fitness"):
        es.tell(state, es.ESParams(2, 4, 3), es.ask(state, es.ESParams(2, 4, 3), _gen(1)), [1.0])


def test_ask_from_draws_made_ahead_equals_ask_from_the_generator_and_the_reference_formula():
    """The stage loop draws generation g+1's numbers while g is evaluated; the offspring must not change."""
    params = es.ESParams(5, 40, 30)
    state = es.init(params, _gen(3))
    direct = es.ask(state, params, _gen(4))
    ahead = es.ask(state, params, es.draw(params, _gen(4)))
    # the formula as first written (parent + σ·z, then clipped), from the same generator; exp is libm's, as
    # the ES's (worker/portable_math.py): numpy's np.exp over an array takes a SIMD path chosen by the CPU,
    # whose last bits differ on an AVX-512 host (issue 28, point 0)
    rng = _gen(4)
    parent = rng.integers(0, params.mu, size=params.lam)
    step = np.array([math.exp(v) for v in params.tau * rng.standard_normal(params.lam)])
    sigma = np.clip(state.sigmas[parent] * step, params.sigma_min, params.sigma_max)
    genes = np.clip(state.parents[parent] + sigma[:, None] * rng.standard_normal((params.lam, params.n)), -1, 1)
    for off in (direct, ahead):
        assert np.array_equal(off.genomes, genes) and np.array_equal(off.sigmas, sigma)
        assert np.array_equal(off.parent, parent) and not off.genomes.flags.writeable
