"""Shipping a finished comparison's champions (paper_comparison/ship.py): the arms at the top, where
``champions import --shipped`` takes them, the ablation's variants apart, what was shipped before kept as
history (an arm the comparison did not run only when --drop says so), and a comparison folder with a bad
file, or a bad place for the history, ships nothing."""

from __future__ import annotations

import json
import shutil

import pytest

from services.experiments.paper_comparison import ship as shipping
from services.experiments.paper_comparison.run import run_comparison
from services.experiments.paper_comparison.ship import ABLATION, ShipError, main, ship
from services.run.references import import_champions, shipped_files
from tests.helpers import sqlite_repository

TINY = {"generations": 1, "lam": 2, "mu": 1, "steps_subtask": 40, "steps_full": 40, "heldout": 1}
VARIANT = "composite-F2+allocation_lam=3"


@pytest.fixture(scope="module")
def comparison(tmp_path_factory):
    root = tmp_path_factory.mktemp("comparison")
    variants = root / "variants"
    variants.mkdir()
    (variants / f"{VARIANT}.json").write_text(
        json.dumps({"arm": "composite-F2", "variant": "allocation_lam=3", "overrides": {**TINY, "allocation_lam": 3}})
    )
    out = root / "out"
    run_comparison(
        preset="smoke",
        trials=2,
        out=out,
        workers=1,
        fitness=("F2",),
        log=lambda m: None,
        report_layouts=1,
        report_steps=40,
        arms=("composite-F2", "single-a-F2"),
        overrides=TINY,
        variants=variants,
        arm_trials={VARIANT: 1},
    )
    return out


def _earlier(tmp_path):
    champions = tmp_path / "champions"
    champions.mkdir()
    (champions / "composite-F2.json").write_text("the earlier comparison's champion\n")
    (champions / "single-a-F1.json").write_text("an arm the new comparison does not run\n")
    return champions


def test_the_arms_ship_at_the_top_the_variants_apart_and_the_earlier_champions_become_history(
    comparison, tmp_path, monkeypatch, capsys
):
    champions, history = _earlier(tmp_path), tmp_path / "v2" / "champions"
    (comparison / "champions" / "single-a-F2" / "notes.txt").write_text("not listed: not shipped")
    monkeypatch.setattr(shipping, "ROOT", comparison.parent)  # the comparison's README by its repository path
    assert main([str(comparison), str(champions), "--history", str(history)]) == 2
    assert "single-a-F1, which the comparison did not run" in capsys.readouterr().err
    assert main([str(comparison), str(champions), "--history", str(history), "--drop", "single-a-F1"]) == 0
    assert "single-a-F1 left to" in capsys.readouterr().out
    assert (history / "composite-F2.json").read_text() == "the earlier comparison's champion\n"
    assert (history / "single-a-F1.json").is_file()

    assert [p.name for p in shipped_files(champions)] == ["composite-F2.json", "single-a-F2.json"]
    index = json.loads((champions / "index.json").read_text())
    assert set(index) == {"composite-F2", "single-a-F2"}
    for arm, entry in index.items():
        assert entry["file"] == f"{arm}.json" and entry["trials"] == 2 and entry["report"] == "out/README.md"
        trials = json.loads((champions / arm / "index.json").read_text())
        assert sorted(trials) == ["trial-0", "trial-1"]
        assert sorted(p.name for p in (champions / arm).iterdir()) == ["index.json", "trial-0.json", "trial-1.json"]
        best = trials[f"trial-{entry['trial']}"]
        assert (champions / f"{arm}.json").read_bytes() == (champions / arm / best["file"]).read_bytes()
        assert (champions / arm / "trial-1.json").read_bytes() == (
            comparison / "champions" / arm / "trial-1.json"
        ).read_bytes()
    variants = json.loads((champions / ABLATION / "index.json").read_text())
    assert set(variants) == {VARIANT} and variants[VARIANT]["report"] == "out/README.md"
    assert shipped_files(champions / ABLATION) == [champions / ABLATION / f"{VARIANT}.json"]
    assert (champions / ABLATION / VARIANT / "trial-0.json").is_file()

    repo = sqlite_repository(f"sqlite:///{tmp_path / 'c.db'}")
    imported = import_champions(repo, shipped_files(champions))
    references = sorted(repo.get_run(i.champion.run_id).spec["reference"]["arm"] for i in imported)
    assert references == ["composite-F2", "single-a-F2"]


def _broken(comparison, tmp_path):
    broken = tmp_path / "broken"
    if broken.exists():
        shutil.rmtree(broken)
    shutil.copytree(comparison, broken)
    return broken


def test_a_bad_file_or_a_bad_place_ships_nothing_and_names_the_problem(comparison, tmp_path, capsys):
    champions = _earlier(tmp_path)
    before = {p.name: p.read_bytes() for p in champions.iterdir()}
    new = tmp_path / "new"
    history = tmp_path / "history"
    history.mkdir()
    drop = ("single-a-F1",)
    with pytest.raises(ShipError, match="exists already"):
        ship(comparison, champions, history, drop)
    with pytest.raises(ShipError, match="lies inside"):
        ship(comparison, champions, champions / "old", drop)
    with pytest.raises(ShipError, match="--drop names single-b-F1"):
        ship(comparison, champions, new, ("single-a-F1", "single-b-F1"))

    broken = _broken(comparison, tmp_path)
    trial = broken / "champions" / "single-a-F2" / "trial-1.json"
    doc = json.loads(trial.read_text())
    doc["sigma"] = 0.5
    trial.write_text(json.dumps(doc))
    assert main([str(broken), str(champions), "--history", str(new), "--drop", "single-a-F1"]) == 2
    err = capsys.readouterr().err
    assert str(trial) in err and "its index records" in err
    trial.write_text("{")
    with pytest.raises(ShipError, match="trial-1.json"):
        ship(broken, champions, new, drop)

    broken = _broken(comparison, tmp_path)  # the arm's file is another trial than its index names
    index = json.loads((broken / "champions" / "index.json").read_text())
    other = 1 - index["single-a-F2"]["trial"]
    shutil.copyfile(
        broken / "champions" / "single-a-F2" / f"trial-{other}.json", broken / "champions" / "single-a-F2.json"
    )
    with pytest.raises(ShipError, match="single-a-F2's best trial"):
        ship(broken, champions, new, drop)

    broken = _broken(comparison, tmp_path)
    (broken / "champions" / "single-a-F2" / "index.json").write_text(json.dumps({"trial-0": "trial-0.json"}))
    with pytest.raises(ShipError, match="must be an object naming its file"):
        ship(broken, champions, new, drop)
    (broken / "summary.json").unlink()
    with pytest.raises(ShipError, match="summary.json is missing"):
        ship(broken, champions, new, drop)

    assert {p.name: p.read_bytes() for p in champions.iterdir()} == before and not new.exists()
    assert not list(tmp_path.glob(".champions.shipping"))
