"""The strategy seam: every evolution strategy is an object with ``init``/``draw``/``ask``/``tell`` and a
codec for its state, registered here under the name a user gives (``--set strategy=cma``).

To add one: a module in this package with a class following ``Strategy``, and a line in ``STRATEGIES``.
The pipeline, the checkpoint and the storage need nothing else: the state travels as a document.
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np

from services.es.state import ESParams, ESState, Offspring


class Strategy(Protocol):
    name: str

    def init(self, params: ESParams, rng: np.random.Generator) -> ESState: ...

    def draw(self, params: ESParams, rng: np.random.Generator) -> Any:
        """The randomness of one ``ask``, taken from ``rng`` (which is keyed by generation); it may be drawn
        in another thread while the previous generation is evaluated."""

    def ask(self, state: ESState, params: ESParams, draws: Any) -> Offspring: ...  # what ``draw`` gave

    def tell(self, state: ESState, params: ESParams, offspring: Offspring, fitness) -> ESState:
        """The next state; NaN fitness (a failed evaluation) ranks below everything."""

    def encode(self, state: ESState) -> bytes: ...

    def decode(self, document: bytes, params: ESParams) -> ESState: ...


def _registry() -> dict[str, Strategy]:
    from services.es.cma_es import CMAES
    from services.es.mu_lambda import MuLambda

    return {s.name: s for s in (MuLambda(), CMAES())}


DEFAULT_STRATEGY = "mu-lambda"
STRATEGY_NAMES = ("mu-lambda", "cma")
"""The names users may give; the paper's (μ,λ)-ES is the default."""


def strategy(name: str) -> Strategy:
    strategies = _registry()
    if name not in strategies:
        raise KeyError(f"unknown strategy {name!r}; known: {sorted(strategies)}")
    return strategies[name]
