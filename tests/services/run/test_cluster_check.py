"""The probe ``swarmevo cluster check`` sends to every node, and how an answer that differs is named
(the check on a cluster of its own: tests/e2e/test_lab_cluster.py)."""

import json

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


def _reports(*problems):
    from services.run.cluster_check import NodeReport

    answer = {"host": "m", "us_per_step": 60.0}
    return [NodeReport(f"n{i}", f"10.0.0.{i + 1}", 8.0, None if p else answer, p) for i, p in enumerate(problems)]


def test_the_command_exits_1_and_names_each_problem(monkeypatch, capsys):
    import services.run.cluster_check as check
    import services.run.evaluators as evaluators
    from services.cli import main

    here = {k: "x" for k in SAME} | {"python": "3.11.7", "swarmevo": "9.9.9", "numpy": "2.4.6"}
    monkeypatch.setattr(evaluators, "connect_ray", lambda **kw: None)
    args = ["cluster", "check", "--address", "10.0.0.1:6379"]

    monkeypatch.setattr(check, "check_cluster", lambda **kw: (here, _reports(None, None)))
    assert main(args) == 0
    assert main([*args, "--expect-nodes", "4"]) == 1  # two machines never joined
    assert "PROBLEM: 2 nodes alive, 4 expected: a machine has not joined" in capsys.readouterr().out

    late = "no answer within 300 s (its CPUs busy with a run, or the node unreachable)"
    monkeypatch.setattr(
        check, "check_cluster", lambda **kw: (here, _reports(None, "numpy 2.3.1, not 2.4.6", late, "dead"))
    )
    assert main(args) == 1
    out = capsys.readouterr().out
    assert "3 nodes alive" in out and "10.0.0.2          8 CPUs  PROBLEM: numpy 2.3.1, not 2.4.6" in out
    assert f"10.0.0.3          8 CPUs  PROBLEM: {late}" in out and "10.0.0.4          8 CPUs  PROBLEM: dead" in out
    assert main([*args, "--json"]) == 1
    assert len(json.loads(capsys.readouterr().out)["problems"]) == 3  # stdout is the JSON alone


def test_an_address_is_required(monkeypatch, capsys):
    from services.cli import main

    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    assert main(["cluster", "check"]) == 2
    assert "--address: give the head's address" in capsys.readouterr().err
