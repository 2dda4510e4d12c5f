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

from worker.seeding import generator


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
        ranks[order[i : j + 1]] = (i + j) / 2 + 1
        t = j - i + 1
        ties += t**3 - t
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


def bootstrap_difference(
    a: list[float], b: list[float], seed: int = 0, resamples: int = 10_000, level: float = 0.95
) -> dict:
    """mean(a) − mean(b) and its percentile bootstrap interval (each group resampled on its own)."""
    x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if len(x) == 0 or len(y) == 0:
        raise ValueError("both groups need at least one value")
    rng = generator(seed)
    dx = x[rng.integers(0, len(x), (resamples, len(x)))].mean(axis=1)
    dy = y[rng.integers(0, len(y), (resamples, len(y)))].mean(axis=1)
    lo, hi = np.quantile(dx - dy, [(1 - level) / 2, (1 + level) / 2])
    return {"difference": float(x.mean() - y.mean()), "low": float(lo), "high": float(hi), "level": level}


# --- at the level of trials (docs/results/small/PROTOCOL.md): a trial's value is its champion's mean over the
# report layouts, and the trial is the unit of replication.


def exact_mann_whitney(a: list[float], b: list[float]) -> dict:
    """U of ``a`` against ``b`` and its exact two-sided p: the share of all C(n1+n2, n1) ways to split the
    pooled values into groups of those sizes whose U lies at least as far from its mean (mid-ranks for
    ties, so it is the exact permutation test with ties). At most 20 values in all."""
    from itertools import combinations

    x, y = [float(v) for v in a], [float(v) for v in b]
    n1, n2 = len(x), len(y)
    if n1 == 0 or n2 == 0:
        raise ValueError("both groups need at least one value")
    if n1 + n2 > 20:
        raise ValueError("the exact test enumerates every split: at most 20 values in all")
    ranks = _mid_ranks(x + y)
    centre = n1 * n2 / 2
    observed = sum(ranks[:n1]) - n1 * (n1 + 1) / 2
    far = abs(observed - centre) - 1e-9
    total = extreme = 0
    for group in combinations(range(n1 + n2), n1):
        u = sum(ranks[i] for i in group) - n1 * (n1 + 1) / 2
        total += 1
        extreme += abs(u - centre) >= far
    return {"u": observed, "p": extreme / total, "n": [n1, n2], "splits": total}


def _mid_ranks(values: list[float]) -> list[float]:
    order = sorted(range(len(values)), key=lambda i: values[i])
    ranks = [0.0] * len(values)
    i = 0
    while i < len(order):
        j = i
        while j + 1 < len(order) and values[order[j + 1]] == values[order[i]]:
            j += 1
        for k in order[i : j + 1]:
            ranks[k] = (i + j) / 2 + 1
        i = j + 1
    return ranks


def vargha_delaney_a12(a: list[float], b: list[float]) -> float:
    """P(X > Y) + ½ P(X = Y) for X from ``a`` and Y from ``b``: 0.5 is no effect, 1 is ``a`` always ahead."""
    if not a or not b:
        raise ValueError("both groups need at least one value")
    wins = sum((x > y) + 0.5 * (x == y) for x in a for y in b)
    return wins / (len(a) * len(b))


def holm(pvalues: list[float]) -> list[float]:
    """Holm's step-down adjusted p-values, in the given order (monotone, at most 1)."""
    m = len(pvalues)
    order = sorted(range(m), key=lambda i: pvalues[i])
    adjusted = [0.0] * m
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * pvalues[i]))
        adjusted[i] = running
    return adjusted


def trial_tests(
    groups: dict[tuple[str, str, str], tuple[list[float], list[float]]], alpha: float = 0.05, seed: int = 0
) -> list[dict]:
    """Each (arm, against, metric) with its two lists of per-trial values: the exact U test, A₁₂, a bootstrap
    interval of the difference of the means that resamples whole trials, and Holm's correction over all of
    them. ``holds``: adjusted p < alpha and A₁₂ > 0.5 (the protocol's rule for a claim)."""
    rows = []
    for (arm, against, metric), (x, y) in groups.items():
        rows.append(
            {
                "arm": arm,
                "against": against,
                "metric": metric,
                "trials": [len(x), len(y)],
                "mann_whitney": exact_mann_whitney(x, y),
                "a12": vargha_delaney_a12(x, y),
                "bootstrap": bootstrap_difference(x, y, seed=seed),
            }
        )
    for row, adjusted in zip(rows, holm([r["mann_whitney"]["p"] for r in rows])):
        row["p_holm"] = adjusted
        row["holds"] = adjusted < alpha and row["a12"] > 0.5
    return rows
