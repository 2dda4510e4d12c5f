"""The (μ, λ) evolution strategy with one self-adapted step size per individual (SPEC §6; Beyer &
Schwefel 2002), as pure functions over a frozen state: ``init``, ``ask``, ``tell``.

The state holds everything a resume needs; the random generator is always an argument, so a resumed run
draws exactly what an uninterrupted one would. Failed evaluations (NaN fitness) can never be selected.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from services.es import document
from services.es.normals import standard_normal
from services.es.state import ESParams, ESState, Offspring, comma_selection, frozen_array, owned_frozen, ranked_fitness
from worker import portable_math

MU_LAMBDA_SIGMA0 = 0.05
"""σ0 of SPEC §6, where none is asked for."""


def initial_sigma(params: ESParams) -> float:
    sigma0 = MU_LAMBDA_SIGMA0 if params.sigma0 is None else params.sigma0
    if not params.sigma_min <= sigma0 <= params.sigma_max:
        raise ValueError(
            f"the (μ,λ)-ES keeps σ within {params.sigma_min:g}..{params.sigma_max:g}, "
            f"so sigma0 must be in it, got {sigma0!r}"
        )
    return sigma0


def init(params: ESParams, rng: np.random.Generator) -> ESState:
    """Initial parents: genes uniform in [lower, upper], σ = σ0."""
    sigma0 = initial_sigma(params)
    parents = rng.uniform(params.lower, params.upper, size=(params.mu, params.n))
    return ESState(
        0,
        frozen_array(parents),
        frozen_array(np.full(params.mu, sigma0)),
        frozen_array(parents[0]),
        sigma0,
        -math.inf,
        -1,
    )


@dataclass(frozen=True, eq=False)
class Draws:
    """The random numbers of one ``ask``. They do not depend on the state, so a coordinator may draw the
    next generation's while the current one is evaluated: drawing λ·n normals is most of ask's cost."""

    parent: np.ndarray  # (λ,) parent indices
    z_sigma: np.ndarray  # (λ,) standard normals for σ
    z_genes: np.ndarray  # (λ, n) standard normals for the genes


def draw(params: ESParams, rng: np.random.Generator) -> Draws:
    parent = rng.integers(0, params.mu, size=params.lam)
    z_sigma = standard_normal(rng, params.lam)
    return Draws(parent, z_sigma, standard_normal(rng, (params.lam, params.n)))


_ROWS = 32
"""ask mutates this many offspring at a time, so that their temporaries stay in cache (0.7 ms instead of
2.3 at λ = 400, n = 883); each element's arithmetic is unchanged."""


def ask(state: ESState, params: ESParams, rng: np.random.Generator | Draws) -> Offspring:
    """λ offspring: pick a parent, mutate its σ log-normally, then its genes with the new σ.

    ``rng`` may be the generator, or what ``draw`` took from it (the same offspring either way).
    """
    given = isinstance(rng, Draws)
    d = rng if isinstance(rng, Draws) else draw(params, rng)
    parent = d.parent
    sigma = state.sigmas[parent] * portable_math.exp(params.tau * d.z_sigma)
    sigma = np.clip(sigma, params.sigma_min, params.sigma_max)
    # Draws made here are this call's own: the genes overwrite their normals, sparing a fresh 2.8 MB array
    # (at λ 400, n 883), whose first touch of each page costs more than the arithmetic.
    genes = np.empty_like(d.z_genes) if given else d.z_genes
    for a in range(0, genes.shape[0], _ROWS):
        # sigma·z + parent, in place: the same two roundings as parent + sigma·z (IEEE + and × commute)
        rows = genes[a : a + _ROWS]
        np.multiply(d.z_genes[a : a + _ROWS], sigma[a : a + _ROWS, None], out=rows)
        rows += state.parents[parent[a : a + _ROWS]]
        np.clip(rows, params.lower, params.upper, out=rows)
    return Offspring(owned_frozen(genes), owned_frozen(sigma), parent)


def tell(state: ESState, params: ESParams, offspring: Offspring, fitness) -> ESState:
    """Comma selection: the best μ offspring become the parents. NaN fitness ranks below everything."""
    return comma_selection(state, params, offspring, ranked_fitness(params, fitness))


class MuLambda:
    """The paper's (μ,λ)-ES as a Strategy: its state is the common part alone."""

    name = "mu-lambda"

    def init(self, params: ESParams, rng: np.random.Generator) -> ESState:
        return init(params, rng)

    def draw(self, params: ESParams, rng: np.random.Generator) -> Draws:
        return draw(params, rng)

    def ask(self, state: ESState, params: ESParams, draws: Draws) -> Offspring:
        return ask(state, params, draws)

    def tell(self, state: ESState, params: ESParams, offspring: Offspring, fitness) -> ESState:
        return tell(state, params, offspring, fitness)

    def encode(self, state: ESState) -> bytes:
        return document.encode(self.name, state)

    def decode(self, blob: bytes, params: ESParams) -> ESState:
        return document.decode(blob, self.name, params)[0]
