"""The comparison's arms and overrides: a subset of arms, settings kept by the folder, errors that name the field."""

import json

import pytest

from services.experiments.paper_comparison.rows import rule_row
from services.experiments.paper_comparison.run import run_comparison
from services.run.experiment import ExperimentSpec
from services.run.submit import submit
from storage.engine import make_engine
from storage.repository import SqlRepository
from tests.helpers import sqlite_repository
from worker.errors import ConfigError

TINY = {
    "generations": 1,
    "lam": 2,
    "mu": 1,
    "steps_subtask": 40,
    "steps_full": 40,
    "heldout": 1,
    "collision_weight": 0.5,
}


def _run(out, **kw):
    args = dict(
        preset="smoke",
        trials=1,
        out=out,
        workers=1,
        fitness=("F2",),
        log=lambda m: None,
        report_layouts=1,
        report_steps=40,
        arms=("composite-F2",),
        overrides=TINY,
    )
    args.update(kw)
    return run_comparison(**args)


def test_one_arm_with_overrides_is_run_and_reported_with_them(tmp_path):
    summary = _run(tmp_path, step_us=80.0)
    assert summary["paper_cost"]["us_per_step"] == 80.0 and not summary["paper_cost"]["measured"]
    assert set(summary["table"]) == {"composite-F2", rule_row("composite-F2"), "scripted reference"}
    assert summary["report_world_steps"] == 3 * 1 * 40  # the arm, its leaves under the rules, the scripted policy
    assert summary["overrides"] == TINY and summary["wall_seconds"] > 0
    readme = (tmp_path / "README.md").read_text()
    assert "--arms composite-F2" in readme and "--set collision_weight=0.5" in readme
    assert "| rule allocation over composite-F2's leaves | 1 |" in readme and "RuleAllocation" in readme
    # the paper preset's cost: the composite's stages timed in its own run, the single arms' not run here
    own = summary["paper_cost"]["stage_step_seconds"]
    assert set(own) == {"exploration", "decomposition", "transportation", "allocation"}
    assert all(v["median"] > 0 and len(v["runs"]) == 1 for v in own.values())
    assert own["decomposition"] == own["transportation"]  # timed together: they share the workers
    rows = {r["arm"]: r for r in summary["paper_cost"]["arms"]}
    assert rows["composite-F2"]["timed_by"] == ["exploration", "decomposition", "transportation", "allocation"]
    assert rows["single-a-F2"]["timed_by"] == ["single-a (bench sim)"]
    for r in rows.values():
        assert all(0 < e <= 1 for w in (64, 256) for e in r[f"efficiency_{w}"])
        assert r["hours_on_256"] < r["hours_on_64"] and r["hours_on_64"] >= r["core_hours"] / 64
    assert "take 80 µs per world step (given with `--step-us`)" in readme and "hours on 256 workers" in readme
    assert json.loads((tmp_path / "summary.json").read_text())["arms"] == ["composite-F2"]
    index = json.loads((tmp_path / "champions" / "index.json").read_text())
    assert index["composite-F2"]["overrides"] == TINY  # what an import of the shipped champion records


def test_a_folder_keeps_its_settings_and_bad_arms_are_named(tmp_path):
    _run(tmp_path)
    with pytest.raises(ConfigError, match="another --out"):
        _run(tmp_path, trials=2, overrides={**TINY, "collision_weight": 1.0})
    repo = SqlRepository(make_engine(f"sqlite:///{tmp_path / 'comparison.db'}"))
    assert [r.name for r in repo.list_runs()[0]] == ["composite-F2-trial0"]  # trial 1 was not queued either
    with pytest.raises(ConfigError, match="arms"):
        _run(tmp_path / "other", arms=("composite-F3",))
    with pytest.raises(ConfigError, match="overrides.collision_weight"):
        _run(tmp_path / "other", overrides={"collision_weight": -1})
    assert not (tmp_path / "other").exists()  # nothing written for settings that cannot run


def test_a_cancelled_run_is_left_out_of_its_arm_and_named(tmp_path):
    tmp_path.mkdir(exist_ok=True)
    url = f"sqlite:///{tmp_path / 'comparison.db'}"
    repo = sqlite_repository(url)
    spec = ExperimentSpec.make("composite", "F2", "smoke", 1001, TINY)  # trial 1, as the comparison names it
    repo.request_cancel(submit(repo, spec, "composite-F2-trial1").id)
    summary = _run(tmp_path, trials=2)
    assert len(summary["table"]["composite-F2"]["trials"]) == 1 and summary["left_out"] == ["composite-F2-trial1"]
    readme = (tmp_path / "README.md").read_text()
    assert "| composite-F2 | 1 |" in readme and "cancelled before they finished: composite-F2-trial1" in readme


def test_a_baseline_folder_supplies_the_arms_not_run_here_and_is_checked_first(tmp_path):
    """A new setting of composite-F2 against single arms reported by another folder: their rows join the
    table, marked, and the significance tests; a folder reported on other layouts is refused before
    anything runs."""
    base = tmp_path / "base"
    _run(base, arms=("single-a-F2",), overrides={**TINY, "collision_weight": 1.0})
    summary = _run(tmp_path / "new", baseline=base)
    assert summary["table"]["single-a-F2"]["baseline"] == str(base)
    assert summary["baseline"] == {"folder": str(base), "arms": ["single-a-F2"]}
    assert summary["report_world_steps"] == 3 * 1 * 40  # the baseline's row was evaluated in its own folder
    assert {(r["arm"], r["against"]) for r in summary["significance"]} == {("composite-F2", "single-a-F2")}
    readme = (tmp_path / "new" / "README.md").read_text()
    assert "| single-a-F2 (baseline) | 1 |" in readme and f"--baseline {base}" in readme
    with pytest.raises(ConfigError, match="baseline.*other layouts"):
        _run(tmp_path / "other", baseline=base, report_layouts=2)
    with pytest.raises(ConfigError, match="baseline.*no summary.json"):
        _run(tmp_path / "other", baseline=tmp_path / "nowhere")
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "summary.json").write_text("{not json")
    with pytest.raises(ConfigError, match="baseline.*JSON"):
        _run(tmp_path / "other", baseline=tmp_path / "bad")
    assert not (tmp_path / "other").exists()


def _settings(folder, **arms):
    folder.mkdir(parents=True, exist_ok=True)
    for arm, (setting, overrides) in arms.items():
        (folder / f"{arm}.json").write_text(json.dumps({"arm": arm, "setting": setting, "overrides": overrides}))
    return folder


def test_each_arm_runs_its_settings_file_and_composite_f1_takes_f2s_leaves_from_the_cache(tmp_path):
    settings = _settings(
        tmp_path / "settings",
        **{
            "composite-F1": ("A", {**TINY, "allocation_lam": 3}),
            "composite-F2": ("A", {**TINY, "allocation_lam": 3}),
            "single-a-F2": ("P", {**TINY, "lam": 3}),
        },
    )
    out = tmp_path / "out"
    summary = _run(
        out,
        fitness=("F1", "F2"),
        arms=("composite-F1", "composite-F2", "single-a-F2"),
        overrides={},
        settings=settings,
        trials=2,
        arm_trials={"composite-F1": 1},
    )
    repo = SqlRepository(make_engine(f"sqlite:///{out / 'comparison.db'}"))
    runs = {r.name: r for r in repo.list_runs()[0]}
    assert sorted(runs) == [
        "composite-F1-trial0",
        "composite-F2-trial0",
        "composite-F2-trial1",
        "single-a-F2-trial0",
        "single-a-F2-trial1",
    ]
    assert runs["single-a-F2-trial1"].spec["overrides"] == {**TINY, "lam": 3}
    assert runs["composite-F2-trial0"].spec["overrides"] == {**TINY, "allocation_lam": 3}
    # composite-F1 ran first (the arms' order), so composite-F2's trial of the same seed took its leaves
    trial0 = summary["table"]["composite-F2"]["trials"][0]
    assert trial0["cached_stages"] == {
        s: "composite-F1-trial0" for s in ("decomposition", "exploration", "transportation")
    }
    assert summary["table"]["composite-F2"]["trials"][1]["cached_stages"] == {}  # seed 1001 has no F1 trial
    assert summary["arm_settings"]["arms"]["composite-F1"] == {
        "setting": "A",
        "trials": 1,
        "overrides": {**TINY, "allocation_lam": 3},
    }
    index = json.loads((out / "champions" / "composite-F2" / "index.json").read_text())
    assert set(index["trial-0"]["cached_stages"]) == {"exploration", "decomposition", "transportation"}
    # the cached leaves by content too: the same as composite-F1's trial on the same seed, which evolved them
    f1 = json.loads((out / "champions" / "composite-F1" / "index.json").read_text())
    assert index["trial-0"]["leaves_sha256"] == f1["trial-0"]["leaves_sha256"]
    assert set(index["trial-0"]["leaves_sha256"]) == {"exploration", "decomposition", "transportation"}
    assert index["trial-0"]["setting"] == f1["trial-0"]["setting"] == "A"
    single = json.loads((out / "champions" / "single-a-F2" / "index.json").read_text())
    assert single["trial-0"]["leaves_sha256"] == {} and single["trial-0"]["setting"] == "P"
    shipped = json.loads((out / "champions" / "index.json").read_text())
    assert shipped["single-a-F2"]["overrides"] == {**TINY, "lam": 3}
    assert shipped["composite-F1"]["trials"] == 1 and shipped["composite-F2"]["trials"] == 2  # each arm's own
    readme = (out / "README.md").read_text()
    assert f"--settings {settings}" in readme and "--arm-trials composite-F1=1" in readme
    assert "--report-layouts 1 --report-steps 40" in readme
    assert "composite-F2 trial 0: exploration, decomposition, transportation from composite-F1-trial0" in readme
    assert "* single-a-F2: P, " in readme and "; 2 trials" in readme


def test_bad_settings_files_and_arm_trials_are_named_and_nothing_is_written(tmp_path):
    folder = _settings(tmp_path / "settings", **{"composite-F2": ("A", {"allocation_lam": 0})})
    with pytest.raises(ConfigError, match=r"composite-F2.json: overrides.allocation_lam"):
        _run(tmp_path / "out", settings=folder)
    (folder / "composite-F2.json").write_text('{"arm": "single-a-F2", "overrides": {}}')
    with pytest.raises(ConfigError, match="arm: is 'single-a-F2'"):
        _run(tmp_path / "out", settings=folder)
    (folder / "composite-F2.json").write_text("[1, 2")
    with pytest.raises(ConfigError, match="not valid JSON"):
        _run(tmp_path / "out", settings=folder)
    with pytest.raises(ConfigError, match=r"single-a-F2.json: missing"):
        _run(tmp_path / "out", settings=folder, arms=("single-a-F2",))
    with pytest.raises(ConfigError, match="arm-trials"):
        _run(tmp_path / "out", arm_trials={"single-b-F2": 3})
    assert not (tmp_path / "out").exists()


def test_an_ablations_variants_run_beside_their_arm_take_its_leaves_and_are_described_not_tested(tmp_path):
    variants = tmp_path / "variants"
    variants.mkdir()
    (variants / "composite-F2+allocation_lam=3.json").write_text(
        json.dumps({"arm": "composite-F2", "variant": "allocation_lam=3", "overrides": {**TINY, "allocation_lam": 3}})
    )
    out = tmp_path / "out"
    summary = _run(
        out,
        arms=("composite-F2", "single-a-F2"),
        trials=2,
        variants=variants,
        arm_trials={"composite-F2+allocation_lam=3": 1},
    )
    name = "composite-F2+allocation_lam=3"
    assert summary["arms"] == ["composite-F2", "single-a-F2", name]
    trial = summary["table"][name]["trials"][0]
    assert trial["trial"] == 0 and trial["cached_stages"] == {
        s: "composite-F2-trial0" for s in ("exploration", "decomposition", "transportation")
    }
    assert "rule_collected" in trial and f"rule allocation over {name}'s leaves" in summary["table"]
    assert {(r["arm"], r["against"]) for r in summary["trial_tests"]} == {("composite-F2", "single-a-F2")}
    assert {r["arm"] for r in summary["significance"]} == {"composite-F2"}
    readme = (out / "README.md").read_text()
    assert "## Ablation" in readme and f"| {name} | `allocation_lam = 3`" in readme
    assert f"--variants {variants}" in readme and f"--arm-trials {name}=1" in readme
    assert "--arms composite-F2,single-a-F2 " in readme
    assert (out / "champions" / name / "trial-0.json").is_file()
    assert summary["arm_kinds"][name]["variant_of"] == "composite-F2" and trial["seed"] == 1000
    assert (out / "ablation.png").is_file() and "](ablation.png)" in readme


def test_badly_named_variant_files_are_refused(tmp_path):
    variants = tmp_path / "variants"
    variants.mkdir()
    (variants / "composite-F9+x.json").write_text(json.dumps({"overrides": {}}))
    with pytest.raises(ConfigError, match=r"composite-F9\+x.json: must be named <arm>\+<variant>.json"):
        _run(tmp_path / "out", variants=variants)
    (variants / "composite-F9+x.json").unlink()
    with pytest.raises(ConfigError, match="has no <arm>"):
        _run(tmp_path / "out", variants=variants)
    assert not (tmp_path / "out").exists()


def test_arm_trials_parse_names_that_hold_an_equals_sign():
    from services.cli.experiments import parse_arm_trials

    assert parse_arm_trials(["composite-F1=5", "composite-F2+allocation_lam=100=3"]) == {
        "composite-F1": 5,
        "composite-F2+allocation_lam=100": 3,
    }
    for bad in ("composite-F1", "composite-F1=0", "=3", "composite-F1=x"):
        with pytest.raises(ConfigError, match="--arm-trials"):
            parse_arm_trials([bad])


def _doc(name):
    from pathlib import Path

    from services.run.documents.parse import load_source

    root = Path(__file__).resolve().parents[3] / "experiments"
    return load_source(root / name)


def test_documents_are_compared_like_the_papers_arms_sharing_their_stages_through_the_cache(tmp_path):
    documents = {"composite-F2": _doc("paper/composite-F2.yaml"), "depth-2": _doc("examples/depth-2.yaml")}
    summary = _run(
        tmp_path,
        arms=None,
        documents=documents,
        document_files=["A.yaml", "B.yaml"],
        overrides={**TINY, "allocation_lam": 2},
    )
    assert summary["arms"] == ["composite-F2", "depth-2"] and summary["documents"] == ["A.yaml", "B.yaml"]
    assert summary["arm_kinds"]["depth-2"] == {
        "experiment": "composite",
        "fitness": "F2",
        "top": "allocation",
        "variant_of": None,
    }
    trial = summary["table"]["depth-2"]["trials"][0]
    # the depth-2 tree's leaves are the paper's: taken from composite-F2's run of the same seed
    assert trial["cached_stages"] == {
        s: "composite-F2-trial0" for s in ("exploration", "decomposition", "transportation")
    }
    assert rule_row("composite-F2") in summary["table"] and rule_row("depth-2") not in summary["table"]
    readme = (tmp_path / "README.md").read_text()
    assert "Regenerate: `swarmevo experiment compare A.yaml B.yaml --preset smoke --trials 1 " in readme
    with pytest.raises(ConfigError, match="different worlds"):
        _run(
            tmp_path / "worlds",
            arms=None,
            documents={"a": _doc("paper/composite-F2.yaml"), "b": _doc("examples/swarm-60.yaml")},
        )
    assert not (tmp_path / "worlds").exists()


def test_a_folder_of_short_form_runs_resumes_as_the_shipped_documents(tmp_path):
    url = f"sqlite:///{tmp_path / 'comparison.db'}"
    repo = sqlite_repository(url)
    old = submit(repo, ExperimentSpec.make("composite", "F2", "smoke", 1000, TINY), "composite-F2-trial0")
    repo.engine.dispose()
    logged = []
    summary = _run(tmp_path, log=logged.append)
    assert not any("queued" in m for m in logged)  # the run there is the document's run: resumed, not queued
    assert summary["table"]["composite-F2"]["trials"][0]["run_id"] == old.id


def test_a_document_whose_root_has_its_own_name_is_compared_by_that_champion(tmp_path):
    doc = _doc("examples/depth-2.yaml")
    doc["tree"]["name"] = "boss"
    summary = _run(tmp_path, arms=None, documents={"boss-tree": doc}, overrides={**TINY, "allocation_lam": 2})
    assert summary["arm_kinds"]["boss-tree"]["top"] == "boss"
    trial = summary["table"]["boss-tree"]["trials"][0]
    assert json.loads((tmp_path / "champions" / "boss-tree" / "trial-0.json").read_text())["task"] == "allocation"
    assert 0 <= trial["collected"] and "subtask_shares" in trial
    with pytest.raises(ConfigError, match="cannot name an arm"):
        _run(tmp_path / "bad", arms=None, documents={"index": doc})
