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


def test_the_exact_test_on_three_against_three_cannot_go_below_one_tenth():
    from services.experiments.paper_comparison.stats import exact_mann_whitney

    r = exact_mann_whitney([4, 5, 6], [1, 2, 3])
    assert r["u"] == 9.0 and r["splits"] == 20 and r["p"] == pytest.approx(0.1)  # 2 of the 20 splits
    assert exact_mann_whitney([1, 2, 3], [4, 5, 6])["p"] == pytest.approx(0.1)
    assert exact_mann_whitney([5, 5, 5], [5, 5, 5])["p"] == 1.0


def test_the_exact_test_matches_a_hand_count_with_ties_and_eight_against_eight():
    from services.experiments.paper_comparison.stats import exact_mann_whitney

    # 8 against 8 fully separated: 2 of C(16, 8) = 12870 splits are as extreme
    r = exact_mann_whitney(list(range(10, 18)), list(range(8)))
    assert r["splits"] == 12870 and r["p"] == pytest.approx(2 / 12870)
    # with ties: [1, 2 | 2, 3]: mid-ranks 1, 2.5 | 2.5, 4; U = 0.5, centre 2; the splits' U are
    # 0.5 (x2: {1,2.5}), 2 ({1,4}), 2 ({2.5,2.5}), 3.5 (x2: {2.5,4}): 4 of 6 as far as 0.5 from 2
    assert exact_mann_whitney([1, 2], [2, 3])["p"] == pytest.approx(4 / 6)
    with pytest.raises(ValueError, match="at most 20"):
        exact_mann_whitney(list(range(11)), list(range(10)))


def test_a12_and_holm():
    from services.experiments.paper_comparison.stats import holm, trial_tests, vargha_delaney_a12

    assert vargha_delaney_a12([3, 4], [1, 2]) == 1.0 and vargha_delaney_a12([1, 2], [3, 4]) == 0.0
    assert vargha_delaney_a12([2, 2], [2, 2]) == 0.5
    assert vargha_delaney_a12([1, 3], [2, 2]) == 0.5
    # Holm: sorted 0.01, 0.02, 0.04 → 0.03, 0.04, 0.04 (monotone), back in the given order
    assert holm([0.04, 0.01, 0.02]) == pytest.approx([0.04, 0.03, 0.04])
    assert holm([0.5, 0.9]) == pytest.approx([1.0, 1.0])
    rows = trial_tests(
        {
            ("c", "a", "collected"): (list(range(10, 18)), list(range(8))),
            ("c", "b", "collected"): ([1, 2, 3, 4, 5, 6, 7, 8], [1, 2, 3, 4, 5, 6, 7, 8]),
        }
    )
    assert rows[0]["holds"] and not rows[1]["holds"]
    assert rows[0]["p_holm"] == pytest.approx(2 * 2 / 12870) and rows[1]["p_holm"] == 1.0
