"""The probe ``swarmevo cluster check`` sends to every node, and how an answer that differs is named
(the check on a cluster of its own: tests/e2e/test_lab_cluster.py)."""

from services.run.cluster_check import SAME, differences, probe


def test_the_probe_names_what_a_run_depends_on_and_repeats_its_bits():
    first, second = probe(bench_steps=50), probe(bench_steps=50)
    assert set(SAME) <= set(first)
    assert first["swarmevo"] != "missing" and first["us_per_step"] > 0
    assert {k: first[k] for k in SAME} == {k: second[k] for k in SAME}
    assert differences(first, second) == []


def test_each_difference_is_named_with_both_values():
    here = {key: "x" for key in SAME} | {"numpy": "2.4.6", "episodes": "02cf"}
    there = here | {"numpy": "2.3.1", "episodes": "77aa", "host": "other"}  # the host may differ
    assert differences(here, there) == ["numpy 2.3.1, not 2.4.6", "episodes 77aa, not 02cf"]
