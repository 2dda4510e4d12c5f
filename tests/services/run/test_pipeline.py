"""Smoke-preset runs of all six arms of the paper's comparison, and the evolve command's outputs."""

import csv
import json
import math

import numpy as np
import pytest

from services.run.evaluators import LocalEvaluator
from services.run.experiment import ExperimentSpec
from services.run.pipeline import run_experiment
from tests.helpers import swarmevo
from worker.controllers import artefact as art
from worker.controllers.swarm import controller_from_artefact
from worker.episode import run_episode
from worker.sim.world import World


@pytest.mark.parametrize("experiment", ["composite", "single-a", "single-b"])
@pytest.mark.parametrize("fitness", ["F1", "F2"])
def test_smoke_arm(experiment, fitness):
    spec = ExperimentSpec.make(experiment, fitness, "smoke", 9)
    records = []
    outcomes = run_experiment(spec, LocalEvaluator(), on_generation=records.append)
    expected = (
        ["exploration", "decomposition", "transportation", "allocation"] if experiment == "composite" else [experiment]
    )
    assert sorted(outcomes) == sorted(expected)
    assert len(records) == 2 * len(expected)  # two generations per stage
    top = outcomes[expected[-1]]
    champion = top.champion
    assert champion.task == ("allocation" if experiment == "composite" else experiment)
    assert champion.provenance["heldout"]["seeds"] and math.isfinite(champion.provenance["fitness"])
    if experiment == "composite":
        assert [c.task for c in champion.children] == expected[:3]
        # the frozen children are exactly the sub-stage champions
        for child, name in zip(champion.children, expected[:3]):
            assert np.array_equal(child.genome, outcomes[name].champion.genome)


def test_champion_artefact_reproduces_its_heldout_metrics():
    spec = ExperimentSpec.make("single-b", "F2", "smoke", 4)
    champion = run_experiment(spec, LocalEvaluator())["single-b"].champion
    loaded = art.loads(champion.to_json())
    heldout = loaded.provenance["heldout"]
    world = World()
    results = [
        run_episode(world, controller_from_artefact(loaded, 30), s, loaded.provenance["steps"])
        for s in heldout["seeds"]
    ]
    assert np.mean([r.resources_collected for r in results]) == heldout["resources_collected"]
    assert np.mean([r.sum_d_ir for r in results]) == heldout["sum_d_ir"]
    # and every episode on its own, as the artefact (and the api's champion) carries it
    assert [{k: v for k, v in e.items() if k not in ("seed", "fitness")} for e in heldout["episodes"]] == [
        r.as_dict() for r in results
    ]
    assert [e["seed"] for e in heldout["episodes"]] == heldout["seeds"]
    assert [e["fitness"] for e in heldout["episodes"]] == heldout["episode_fitness"]


def test_same_seed_same_run():
    spec = ExperimentSpec.make("composite", "F1", "smoke", 2)
    a = run_experiment(spec, LocalEvaluator())
    b = run_experiment(spec, LocalEvaluator())
    assert all(a[k].champion == b[k].champion for k in a)

    def timeless(history):
        return [{k: v for k, v in r.as_dict().items() if k not in ("seconds", "evals_per_second")} for r in history]

    assert all(timeless(a[k].history) == timeless(b[k].history) for k in a)


def test_evolve_command_leaves_history_champions_and_plots(tmp_path):
    out = swarmevo(
        "evolve",
        "--experiment",
        "composite",
        "--fitness",
        "F2",
        "--preset",
        "smoke",
        "--seed",
        "1",
        "--out",
        str(tmp_path),
        "--workers",
        "1",
        "--set",
        "lam=5",
    )
    assert out.returncode == 0, out.stderr
    assert "world steps" in out.stderr and "ETA" in out.stderr
    rows = [json.loads(line) for line in (tmp_path / "history.jsonl").read_text().splitlines()]
    assert {r["stage"] for r in rows} == {"exploration", "decomposition", "transportation", "allocation"}
    assert len(list(csv.DictReader((tmp_path / "history.csv").open()))) == len(rows) == 8
    for stage in ("exploration", "decomposition", "transportation", "allocation"):
        art.load(tmp_path / "champions" / f"{stage}.json")
    assert (tmp_path / "fitness.png").stat().st_size > 1000 and (tmp_path / "subtasks.png").stat().st_size > 1000
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["spec"]["overrides"] == {"lam": 5}


def test_evolve_rejects_bad_overrides(tmp_path):
    out = swarmevo(
        "evolve",
        "--experiment",
        "composite",
        "--fitness",
        "F2",
        "--preset",
        "smoke",
        "--seed",
        "1",
        "--out",
        str(tmp_path),
        "--workers",
        "1",
        "--set",
        "lamda=5",
    )
    assert out.returncode == 2 and "overrides.lamda" in out.stderr
    out = swarmevo(
        "evolve",
        "--experiment",
        "composite",
        "--fitness",
        "F2",
        "--preset",
        "smoke",
        "--seed",
        "1",
        "--out",
        str(tmp_path),
        "--workers",
        "1",
        "--set",
        "mu=9",
    )
    assert out.returncode == 2 and "lam" in out.stderr


@pytest.mark.ray
def test_evolve_on_a_local_ray_matches_in_process(tmp_path):
    args = ["evolve", "--experiment", "single-a", "--fitness", "F1", "--preset", "smoke", "--seed", "3"]
    a = swarmevo(*args, "--out", str(tmp_path / "a"), "--workers", "1")
    b = swarmevo(*args, "--out", str(tmp_path / "b"), "--workers", "2")
    assert a.returncode == 0 and b.returncode == 0, b.stderr
    ca = art.load(tmp_path / "a" / "champions" / "single-a.json")
    cb = art.load(tmp_path / "b" / "champions" / "single-a.json")
    assert np.array_equal(ca.genome, cb.genome) and ca.provenance["heldout"] == cb.provenance["heldout"]
