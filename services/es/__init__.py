"""Evolution strategies behind one seam (services/es/strategy.py): the paper's (μ,λ)-ES (the default,
SPEC §6) and CMA-ES. The (μ,λ)-ES's pure functions stay importable from here as before."""

from services.es.mu_lambda import Draws, ask, draw, init, tell
from services.es.state import ESParams, ESState, Offspring, frozen_array, owned_frozen
from services.es.strategy import DEFAULT_STRATEGY, STRATEGY_NAMES, Strategy, strategy

__all__ = [
    "DEFAULT_STRATEGY",
    "STRATEGY_NAMES",
    "Draws",
    "ESParams",
    "ESState",
    "Offspring",
    "Strategy",
    "ask",
    "draw",
    "frozen_array",
    "init",
    "owned_frozen",
    "strategy",
    "tell",
]
