"""What every strategy shares: its parameters, its state's common part and the offspring of one ask.

The common part is what the pipeline reads (the parents and the best so far, for the champion's choice
and the progress); ``inner`` is the strategy's own state, opaque to everything but the strategy.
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
    sigma0: float | None = None
    """The initial step size; None: the strategy's own (MU_LAMBDA_SIGMA0, or CMA-ES's share of the range)."""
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
        if not 0 < self.sigma_min <= self.sigma_max:
            raise ValueError("need 0 < sigma_min <= sigma_max")
        if self.sigma0 is not None and not 0 < self.sigma0 <= self.upper - self.lower:
            raise ValueError(f"sigma0 must be in (0, {self.upper - self.lower:g}], got {self.sigma0!r}")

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
    inner: object = None
    """The strategy's own state (None for the (μ,λ)-ES, whose state is the common part)."""

    def __eq__(self, other: object) -> bool:
        return (
            isinstance(other, ESState)
            and self.generation == other.generation
            and self.best_sigma == other.best_sigma
            and self.best_generation == other.best_generation
            and (
                self.best_fitness == other.best_fitness
                or (math.isnan(self.best_fitness) and math.isnan(other.best_fitness))
            )
            and all(np.array_equal(getattr(self, f), getattr(other, f)) for f in ("parents", "sigmas", "best_genome"))
        )

    __hash__ = None  # type: ignore[assignment]


@dataclass(frozen=True, eq=False)
class Offspring:
    genomes: np.ndarray  # (λ, n)
    sigmas: np.ndarray  # (λ,)
    parent: np.ndarray  # (λ,) index of the parent each came from
    inner: object = None
    """The strategy's own state after this ask, which its tell continues from (None for the (μ,λ)-ES)."""


def ranked_fitness(params: ESParams, fitness) -> np.ndarray:
    """The λ fitness values as float64, a failed evaluation (NaN) ranked below everything (−inf)."""
    f = np.asarray(fitness, dtype=np.float64)
    if f.shape != (params.lam,):
        raise ValueError(f"expected {params.lam} fitness values, got shape {f.shape}")
    return np.where(np.isnan(f), -np.inf, f)


def comma_selection(
    state: ESState,
    params: ESParams,
    offspring: Offspring,
    ranked: np.ndarray,
    parent_sigmas: np.ndarray | None = None,
    inner: object = None,
) -> ESState:
    """The next common state: the best μ offspring as the parents (their own σ unless ``parent_sigmas``
    is given), and the best so far. Ties keep offspring order, so the choice is deterministic."""
    order = np.argsort(-ranked, kind="stable")
    keep = order[: params.mu]
    best = int(order[0])
    improved = ranked[best] > state.best_fitness
    return ESState(
        generation=state.generation + 1,
        parents=frozen_array(offspring.genomes[keep]),
        sigmas=frozen_array(offspring.sigmas[keep] if parent_sigmas is None else parent_sigmas),
        best_genome=frozen_array(offspring.genomes[best]) if improved else state.best_genome,
        best_sigma=float(offspring.sigmas[best]) if improved else state.best_sigma,
        best_fitness=float(ranked[best]) if improved else state.best_fitness,
        best_generation=state.generation if improved else state.best_generation,
        inner=inner,
    )
