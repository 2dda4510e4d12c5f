"""Is one arm better than another? Mann–Whitney U and a bootstrap interval over per-layout results.

The comparison has few trials (3 at the small preset) and many report layouts each, so both tests pool
every trial's per-layout results of an arm: they answer whether this arm's champions, as a group, do better
on unseen layouts, not whether its evolution is better in general (that would need more trials).
Counts of collected resources have many ties, so the U test uses the normal approximation with the tie
correction and a continuity correction (n ≥ 20 per group here, where it is accurate).
"""

from __future__ import annotations

import math

import numpy as np


def mann_whitney_u(a: list[float], b: list[float]) -> dict:
    """U of ``a`` against ``b``, and the two-sided p-value (normal approximation, ties corrected)."""
    x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    n1, n2 = len(x), len(y)
    if n1 == 0 or n2 == 0:
        raise ValueError("both groups need at least one value")
    values = np.concatenate([x, y])
    order = np.argsort(values, kind="mergesort")
    ranks = np.empty(len(values))
    sorted_values = values[order]
    i = 0
    ties = 0.0
    while i < len(values):  # mid-ranks for runs of equal values
        j = i
        while j + 1 < len(values) and sorted_values[j + 1] == sorted_values[i]:
            j += 1
        ranks[order[i:j + 1]] = (i + j) / 2 + 1
        t = j - i + 1
        ties += t ** 3 - t
        i = j + 1
    u = float(ranks[:n1].sum() - n1 * (n1 + 1) / 2)
    n = n1 + n2
    mean = n1 * n2 / 2
    var = n1 * n2 / 12 * ((n + 1) - ties / (n * (n - 1))) if n > 1 else 0.0
    if var <= 0.0:  # every value equal: no evidence either way
        return {"u": u, "z": 0.0, "p": 1.0, "n": [n1, n2]}
    z = (abs(u - mean) - 0.5) / math.sqrt(var)
    z = max(z, 0.0) * (1.0 if u >= mean else -1.0)
    return {"u": u, "z": z, "p": math.erfc(abs(z) / math.sqrt(2)), "n": [n1, n2]}


def bootstrap_difference(a: list[float], b: list[float], seed: int = 0, resamples: int = 10_000,
                         level: float = 0.95) -> dict:
    """mean(a) − mean(b) and its percentile bootstrap interval (each group resampled on its own)."""
    x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if len(x) == 0 or len(y) == 0:
        raise ValueError("both groups need at least one value")
    rng = np.random.default_rng(seed)
    dx = x[rng.integers(0, len(x), (resamples, len(x)))].mean(axis=1)
    dy = y[rng.integers(0, len(y), (resamples, len(y)))].mean(axis=1)
    lo, hi = np.quantile(dx - dy, [(1 - level) / 2, (1 + level) / 2])
    return {"difference": float(x.mean() - y.mean()), "low": float(lo), "high": float(hi), "level": level}
