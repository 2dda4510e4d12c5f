"""The fitness functions of the paper (Eqs. 1–5, SPEC §5), computed from an episode's result."""

from __future__ import annotations

import math
from functools import partial
from typing import Callable

from worker.sim.metrics import EpisodeResult

PAPER_COLLISION_WEIGHT = 1.0


def f_exploration(r: EpisodeResult, collision_weight: float = PAPER_COLLISION_WEIGHT) -> float:
    """Eq. 1: F_ex = ΣP_s / M − w·C, with w = 1 in the paper.

    C counts the collisions of the whole swarm, so with 30 robots starting packed in the nest it outgrows
    ΣP_s/M (at most 100) as soon as the swarm moves; w < 1 (1/30: per robot) is the calibration a user may try.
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
    "F_ex": f_exploration,
    "F_de": f_decomposition,
    "F_tr": f_transportation,
    "F1": f1,
    "F2": f2,
}


def fitness_function(name: str, collision_weight: float = PAPER_COLLISION_WEIGHT) -> Callable[[EpisodeResult], float]:
    """The named fitness; ``collision_weight`` is the w of F_ex (the others have no C term)."""
    if name not in FITNESS:
        raise ValueError(f"fitness must be one of {tuple(FITNESS)}, got {name!r}")
    if not (isinstance(collision_weight, (int, float)) and math.isfinite(collision_weight) and collision_weight >= 0):
        raise ValueError(f"collision_weight must be a finite number ≥ 0, got {collision_weight!r}")
    if name == "F_ex":
        return partial(f_exploration, collision_weight=float(collision_weight))
    return FITNESS[name]
