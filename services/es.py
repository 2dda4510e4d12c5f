"""The (μ, λ) evolution strategy with one self-adapted step size per individual (SPEC §6; Beyer &
Schwefel 2002), as pure functions over a frozen state: ``init``, ``ask``, ``tell``.

The state holds everything a resume needs; the random generator is always an argument, so a resumed run
draws exactly what an uninterrupted one would. Failed evaluations (NaN fitness) can never be selected.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ESParams:
    mu: int
    """Parents kept each generation."""
    lam: int
    """Offspring per generation (λ ≥ μ: comma selection)."""
    n: int
    """Genome length."""
    sigma0: float = 0.05
    sigma_min: float = 1e-4
    sigma_max: float = 0.2
    lower: float = -1.0
    upper: float = 1.0

    def __post_init__(self) -> None:
        for name in ("mu", "lam", "n"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"{name} must be a positive integer, got {v!r}")
        if self.lam < self.mu:
            raise ValueError(f"lam ({self.lam}) must be at least mu ({self.mu}) for comma selection")
        if not 0 < self.sigma_min <= self.sigma0 <= self.sigma_max:
            raise ValueError("need 0 < sigma_min <= sigma0 <= sigma_max")

    @property
    def tau(self) -> float:
        return 1.0 / math.sqrt(2.0 * self.n)


def frozen_array(a) -> np.ndarray:
    """A read-only float64 copy: the state's arrays cannot be changed behind its back."""
    a = np.array(a, dtype=np.float64)
    a.setflags(write=False)
    return a


def owned_frozen(a: np.ndarray) -> np.ndarray:
    """Read-only without a copy: for an array just made here, that nothing else holds."""
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class ESState:
    generation: int
    """Generations told so far."""
    parents: np.ndarray  # (μ, n)
    sigmas: np.ndarray  # (μ,)
    best_genome: np.ndarray  # the best offspring of the run so far (n,); parents[0] before any tell
    best_sigma: float
    best_fitness: float  # -inf before any tell
    best_generation: int

    def __eq__(self, other: object) -> bool:
        return (isinstance(other, ESState) and self.generation == other.generation
                and self.best_sigma == other.best_sigma and self.best_generation == other.best_generation
                and (self.best_fitness == other.best_fitness
                     or (math.isnan(self.best_fitness) and math.isnan(other.best_fitness)))
                and all(np.array_equal(getattr(self, f), getattr(other, f))
                        for f in ("parents", "sigmas", "best_genome")))

    __hash__ = None  # type: ignore[assignment]


@dataclass(frozen=True, eq=False)
class Offspring:
    genomes: np.ndarray  # (λ, n)
    sigmas: np.ndarray  # (λ,)
    parent: np.ndarray  # (λ,) index of the parent each came from


def init(params: ESParams, rng: np.random.Generator) -> ESState:
    """Initial parents: genes uniform in [lower, upper], σ = σ0."""
    parents = rng.uniform(params.lower, params.upper, size=(params.mu, params.n))
    return ESState(0, frozen_array(parents), frozen_array(np.full(params.mu, params.sigma0)), frozen_array(parents[0]),
                   params.sigma0, -math.inf, -1)


@dataclass(frozen=True, eq=False)
class Draws:
    """The random numbers of one ``ask``. They do not depend on the state, so a coordinator may draw the
    next generation's while the current one is evaluated: drawing λ·n normals is most of ask's cost."""

    parent: np.ndarray  # (λ,) parent indices
    z_sigma: np.ndarray  # (λ,) standard normals for σ
    z_genes: np.ndarray  # (λ, n) standard normals for the genes


def draw(params: ESParams, rng: np.random.Generator) -> Draws:
    parent = rng.integers(0, params.mu, size=params.lam)
    z_sigma = rng.standard_normal(params.lam)
    return Draws(parent, z_sigma, rng.standard_normal((params.lam, params.n)))


def ask(state: ESState, params: ESParams, rng: np.random.Generator | Draws) -> Offspring:
    """λ offspring: pick a parent, mutate its σ log-normally, then its genes with the new σ.

    ``rng`` may be the generator, or what ``draw`` took from it (the same offspring either way).
    """
    d = rng if isinstance(rng, Draws) else draw(params, rng)
    parent = d.parent
    sigma = state.sigmas[parent] * np.exp(params.tau * d.z_sigma)
    sigma = np.clip(sigma, params.sigma_min, params.sigma_max)
    # sigma·z + parent, in place: the same two roundings as parent + sigma·z (IEEE + and × commute)
    genes = np.multiply(d.z_genes, sigma[:, None])
    genes += state.parents[parent]
    np.clip(genes, params.lower, params.upper, out=genes)
    return Offspring(owned_frozen(genes), owned_frozen(sigma), parent)


def tell(state: ESState, params: ESParams, offspring: Offspring, fitness) -> ESState:
    """Comma selection: the best μ offspring become the parents. NaN fitness ranks below everything."""
    f = np.asarray(fitness, dtype=np.float64)
    if f.shape != (params.lam,):
        raise ValueError(f"expected {params.lam} fitness values, got shape {f.shape}")
    ranked = np.where(np.isnan(f), -np.inf, f)
    order = np.argsort(-ranked, kind="stable")  # ties keep offspring order: deterministic
    keep = order[: params.mu]
    best = int(order[0])
    improved = ranked[best] > state.best_fitness
    return ESState(
        generation=state.generation + 1,
        parents=frozen_array(offspring.genomes[keep]),
        sigmas=frozen_array(offspring.sigmas[keep]),
        best_genome=frozen_array(offspring.genomes[best]) if improved else state.best_genome,
        best_sigma=float(offspring.sigmas[best]) if improved else state.best_sigma,
        best_fitness=float(ranked[best]) if improved else state.best_fitness,
        best_generation=state.generation if improved else state.best_generation,
    )
