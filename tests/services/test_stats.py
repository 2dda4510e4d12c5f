"""The comparison's tests of one arm against another (services/experiments/paper_comparison/stats.py)."""

import pytest

from services.experiments.paper_comparison.stats import bootstrap_difference, mann_whitney_u


def test_mann_whitney_u_matches_the_textbook_normal_approximation():
    # U = 0 for fully separated groups of 3: z = (4.5 − 0.5) / √5.25, p = 0.0809 (as scipy's asymptotic test)
    r = mann_whitney_u([1, 2, 3], [4, 5, 6])
    assert r["u"] == 0.0 and r["n"] == [3, 3]
    assert r["p"] == pytest.approx(0.080856, abs=1e-5)
    assert r["z"] < 0  # the first group is the lower one
    assert mann_whitney_u([4, 5, 6], [1, 2, 3])["u"] == 9.0


def test_ties_get_mid_ranks_and_shrink_the_variance():
    # ranks of [1, 2, 2, 3 | 2, 3, 3, 4]: 1, 3, 3, 6 | 3, 6, 6, 8; U = 13 − 10 = 3
    r = mann_whitney_u([1, 2, 2, 3], [2, 3, 3, 4])
    assert r["u"] == 3.0
    # tie correction: Σ(t³ − t) = 24 + 24 = 48; var = 16/12 · (9 − 48/56)
    z = (abs(3 - 8) - 0.5) / (16 / 12 * (9 - 48 / 56)) ** 0.5
    assert abs(r["z"]) == pytest.approx(z)


def test_equal_groups_give_no_evidence():
    assert mann_whitney_u([5, 5, 5], [5, 5])["p"] == 1.0
    assert mann_whitney_u([1, 2, 3], [1, 2, 3])["p"] == 1.0


def test_the_bootstrap_interval_brackets_the_difference_and_is_reproducible():
    a = [10, 12, 9, 11, 13, 10, 12]
    b = [8, 9, 7, 9, 10, 8]
    r = bootstrap_difference(a, b, seed=3)
    assert r["low"] < r["difference"] < r["high"] and r["low"] > 0
    assert r == bootstrap_difference(a, b, seed=3)


def test_empty_groups_are_refused():
    with pytest.raises(ValueError, match="at least one value"):
        mann_whitney_u([], [1])
    with pytest.raises(ValueError, match="at least one value"):
        bootstrap_difference([1], [])
