"""CMA-ES as the second strategy, from ``cma`` (pycma, Hansen's reference implementation).

pycma minimises, so it is told −fitness; a failed evaluation (NaN) is told a value worse than every
other. Genes stay in [lower, upper] through pycma's BoundTransform. The covariance is diagonal
(sep-CMA-ES, pycma's ``CMA_diagonal``): a full one over the 883 genes of a SingleB network is 6 MB of
state per generation, and the diagonal learns faster in so many dimensions.

No global random state: pycma draws through its ``randn`` option, which here reads from the generator
the pipeline keys by generation, so a resumed run asks what an uninterrupted one asks. The common part of
the state (for the champion's choice) holds the μ best of the last generation and the best so far.
"""

from __future__ import annotations

import copy
import math
import pickle
from typing import Any

import numpy as np

from services.es import document
from services.es.normals import standard_normal
from services.es.state import ESParams, ESState, Offspring, comma_selection, frozen_array, owned_frozen, ranked_fitness

SIGMA0_OF_RANGE = 0.15
"""Initial step size as a share of the gene range (0.3 for weights in [−1, 1])."""


class _Normals:
    """pycma's source of standard normals: the generator of the generation being asked."""

    def __init__(self) -> None:
        self.rng: np.random.Generator | None = None

    def __call__(self, *shape) -> np.ndarray:
        if self.rng is None:
            raise RuntimeError("CMA-ES drew outside an ask")
        return standard_normal(self.rng, shape)

    def __getstate__(self):
        return {"rng": None}  # a stored state never carries a generator: the next ask brings its own


def _cma_version() -> str:
    import cma

    return cma.__version__


def _drop_last_population(inner) -> None:
    """What pycma keeps of the population just told, for inspection only (the next ask and tell overwrite
    it), and its data logger: three λ×n arrays that would make every stored state megabytes."""
    inner.pop_sorted = None
    inner.ary = []
    inner._tell2_args = {}
    inner.logger = None


class CMAES:
    name = "cma"

    def init(self, params: ESParams, rng: np.random.Generator) -> ESState:
        import cma

        x0 = rng.uniform(params.lower, params.upper, params.n)
        sigma0 = SIGMA0_OF_RANGE * (params.upper - params.lower) if params.sigma0 is None else params.sigma0
        normals = _Normals()
        inner = cma.CMAEvolutionStrategy(
            x0,
            sigma0,
            {
                "popsize": params.lam,
                "bounds": [params.lower, params.upper],
                "CMA_diagonal": True,
                "randn": normals,
                "seed": math.nan,
                "verbose": -9,
                "verb_disp": 0,
                "verb_log": 0,
                "maxfevals": math.inf,
                "maxiter": math.inf,
                "tolfun": 0,
                "tolx": 0,
                "tolstagnation": math.inf,
            },
        )
        inner.swarmevo_normals = normals
        _drop_last_population(inner)
        parents = frozen_array(np.tile(x0, (params.mu, 1)))
        return ESState(
            0, parents, frozen_array(np.full(params.mu, sigma0)), frozen_array(x0), sigma0, -math.inf, -1, inner
        )

    def draw(self, params: ESParams, rng: np.random.Generator) -> np.random.Generator:
        return rng  # pycma draws inside ask, from this generator

    def ask(self, state: ESState, params: ESParams, draws: np.random.Generator) -> Offspring:
        inner: Any = copy.deepcopy(state.inner)  # pycma's CMAEvolutionStrategy; the given state stays as it was
        inner.swarmevo_normals.rng = draws
        try:
            genomes = np.array(inner.ask(), dtype=np.float64)
        finally:
            inner.swarmevo_normals.rng = None
        return Offspring(
            owned_frozen(genomes),
            owned_frozen(np.full(params.lam, float(inner.sigma))),
            np.zeros(params.lam, dtype=np.int64),
            inner,
        )

    def tell(self, state: ESState, params: ESParams, offspring: Offspring, fitness) -> ESState:
        ranked = ranked_fitness(params, fitness)
        cost = -ranked
        finite = cost[np.isfinite(cost)]
        worst = (finite.max() + 1.0 + abs(finite.max())) if finite.size else 1e300
        cost = np.where(np.isfinite(cost), cost, worst)
        inner: Any = copy.deepcopy(offspring.inner)
        inner.tell([np.array(g) for g in offspring.genomes], cost.tolist())
        _drop_last_population(inner)
        # the μ best of this generation stand for the champion's choice, at the step size pycma now holds
        return comma_selection(state, params, offspring, ranked, np.full(params.mu, float(inner.sigma)), inner)

    def encode(self, state: ESState) -> bytes:
        inner = np.frombuffer(pickle.dumps(state.inner, protocol=4), dtype=np.uint8)
        return document.encode(self.name, state, {"cma": inner, "cma_version": np.array(_cma_version())})

    def decode(self, blob: bytes, params: ESParams) -> ESState:
        state, extra = document.decode(blob, self.name, params)
        written = str(extra.get("cma_version", ""))
        if written != _cma_version():
            raise document.StateDocumentError(
                f"this CMA-ES state was written by cma {written}; cma "
                f"{_cma_version()} is installed, and its state may differ between "
                f"versions: install cma {written} to resume this run"
            )
        # The document is this service's own database content, written by encode above.
        inner = pickle.loads(extra["cma"].tobytes())
        return ESState(
            state.generation,
            state.parents,
            state.sigmas,
            state.best_genome,
            state.best_sigma,
            state.best_fitness,
            state.best_generation,
            inner,
        )
