"""The fitness functions of the paper (Eqs. 1–5, SPEC §5), computed from an episode's result."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import fields
from functools import partial

from worker.names import FinalFitness
from worker.sim.metrics import EpisodeResult

V1_COLLISION_WEIGHT = 1.0
"""SPEC v1's reading of Eq. 1: C is the swarm's total."""
PAPER_ROBOTS = 30


def per_robot_weight(n_robots: int) -> float:
    """SPEC v2's reading of Eq. 1: C counted per robot, w = 1/N."""
    return 1.0 / n_robots


def f_exploration(r: EpisodeResult, collision_weight: float) -> float:
    """Eq. 1: F_ex = ΣP_s / M − w·C.

    The paper does not say whether C is the swarm's total or per robot. With the total (w = 1, SPEC v1) a
    swarm of 30 that moves collides hundreds of times an episode while ΣP_s/M is at most 100, so standing
    still wins; SPEC v2 counts collisions per robot (w = 1/N), which keeps the pressure to avoid them.
    """
    return r.coverage - collision_weight * r.collisions


def f_decomposition(r: EpisodeResult) -> float:
    """Eq. 2: F_de = ΣD_rp + R."""
    return r.sum_d_rp + r.r_decomposition


def f_transportation(r: EpisodeResult) -> float:
    """Eq. 3: F_tr = ΣD_ir + R."""
    return r.sum_d_ir + r.r_transportation


def f1(r: EpisodeResult) -> float:
    """Eq. 4: F1 = ΣD_ir, the original objective only."""
    return r.sum_d_ir


def f2(r: EpisodeResult) -> float:
    """Eq. 5: F2 = ΣD_ir + 0.1·ΣP_s/M + 0.1·ΣD_rp, with bootstrapping terms."""
    return r.sum_d_ir + 0.1 * r.coverage + 0.1 * r.sum_d_rp


FITNESS: dict[str, Callable[[EpisodeResult], float]] = {
    "F_ex": partial(f_exploration, collision_weight=per_robot_weight(PAPER_ROBOTS)),
    "F_de": f_decomposition,
    "F_tr": f_transportation,
    FinalFitness.F1: f1,
    FinalFitness.F2: f2,
}


SUM_PREFIX = "sum:"
ACCOUNTING = tuple(f.name for f in fields(EpisodeResult) if f.name != "steps")
"""What the world counts in an episode (worker/sim/metrics.py), the terms of a weighted-sum fitness."""


def weighted_sum(weights: dict[str, float]) -> str:
    """The canonical name of Σ weight·term, e.g. ``sum:coverage=0.1,sum_d_ir=1.0`` (terms in name order)."""
    if not weights:
        raise ValueError("a weighted sum needs at least one term")
    for term, w in weights.items():
        if term not in ACCOUNTING:
            raise ValueError(f"unknown term {term!r}; known: {', '.join(ACCOUNTING)}")
        if isinstance(w, bool) or not isinstance(w, (int, float)) or not math.isfinite(w):
            raise ValueError(f"the weight of {term} must be a finite number, got {w!r}")
    return SUM_PREFIX + ",".join(f"{t}={float(weights[t])!r}" for t in sorted(weights))


def _sum_of(name: str) -> Callable[[EpisodeResult], float]:
    terms = []
    for part in name[len(SUM_PREFIX) :].split(","):
        term, _, weight = part.partition("=")
        try:
            terms.append((term, float(weight)))
        except ValueError:
            raise ValueError(f"{name!r} is not a weighted sum (term=weight,...)") from None
    weighted_sum(dict(terms))  # validates

    def score(r: EpisodeResult) -> float:
        total = 0.0
        for term, weight in terms:  # in name order: the same sum, bit for bit, wherever it runs
            total += weight * getattr(r, term)
        return total

    return score


def fitness_function(
    name: str, collision_weight: float | None = None, n_robots: int = PAPER_ROBOTS
) -> Callable[[EpisodeResult], float]:
    """The named fitness (or a weighted sum of accounting terms, ``weighted_sum``); ``collision_weight`` is
    the w of F_ex (the others have no C term), None for the default 1/N of a swarm of ``n_robots``."""
    if name.startswith(SUM_PREFIX):
        if collision_weight is not None:
            raise ValueError("collision_weight applies to F_ex only; a weighted sum weighs collisions itself")
        return _sum_of(name)
    if name not in FITNESS:
        raise ValueError(f"fitness must be one of {tuple(FITNESS)}, got {name!r}")
    if collision_weight is None:
        collision_weight = per_robot_weight(n_robots)
    if (
        isinstance(collision_weight, bool)
        or not isinstance(collision_weight, (int, float))
        or not math.isfinite(collision_weight)
        or collision_weight < 0
    ):
        raise ValueError(f"collision_weight must be a finite number ≥ 0, got {collision_weight!r}")
    if name == "F_ex":
        return partial(f_exploration, collision_weight=float(collision_weight))
    return FITNESS[name]
