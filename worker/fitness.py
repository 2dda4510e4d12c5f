"""The fitness functions of the paper (Eqs. 1–5, SPEC §5), computed from an episode's result."""

from __future__ import annotations

from typing import Callable

from worker.sim.metrics import EpisodeResult


def f_exploration(r: EpisodeResult) -> float:
    """Eq. 1: F_ex = ΣP_s / M − C."""
    return r.coverage - r.collisions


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
