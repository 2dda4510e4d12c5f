"""Shipping a finished comparison's champions (paper_comparison/ship.py): the arms at the top, where
``champions import --shipped`` takes them, the ablation's variants apart, what was shipped before kept as
history, and a comparison folder with a bad file ships nothing."""

from __future__ import annotations

import json
import shutil

import pytest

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
    return champions


def test_the_arms_ship_at_the_top_the_variants_apart_and_the_earlier_champions_become_history(comparison, tmp_path):
    champions, history = _earlier(tmp_path), tmp_path / "v2" / "champions"
    assert main([str(comparison), str(champions), "--history", str(history)]) == 0
    assert (history / "composite-F2.json").read_text() == "the earlier comparison's champion\n"

    assert [p.name for p in shipped_files(champions)] == ["composite-F2.json", "single-a-F2.json"]
    index = json.loads((champions / "index.json").read_text())
    assert set(index) == {"composite-F2", "single-a-F2"}
    for arm, entry in index.items():
        assert entry["file"] == f"{arm}.json" and entry["trials"] == 2
        assert entry["report"] == str(comparison / "README.md")  # outside the repository: its absolute path
        trials = json.loads((champions / arm / "index.json").read_text())
        assert sorted(trials) == ["trial-0", "trial-1"]
        best = trials[f"trial-{entry['trial']}"]
        assert (champions / f"{arm}.json").read_bytes() == (champions / arm / best["file"]).read_bytes()
        assert (champions / arm / "trial-1.json").read_bytes() == (
            comparison / "champions" / arm / "trial-1.json"
        ).read_bytes()
    variants = json.loads((champions / ABLATION / "index.json").read_text())
    assert set(variants) == {VARIANT} and (champions / ABLATION / VARIANT / "trial-0.json").is_file()

    repo = sqlite_repository(f"sqlite:///{tmp_path / 'c.db'}")
    imported = import_champions(repo, shipped_files(champions))
    assert sorted(repo.get_run(i.champion.run_id).spec["reference"]["arm"] for i in imported) == [
        "composite-F2",
        "single-a-F2",
    ]


def test_a_bad_file_or_an_existing_history_ships_nothing_and_names_the_problem(comparison, tmp_path, capsys):
    champions = _earlier(tmp_path)
    before = sorted(p.name for p in champions.iterdir())
    history = tmp_path / "history"
    history.mkdir()
    with pytest.raises(ShipError, match="exists already"):
        ship(comparison, champions, history)

    broken = tmp_path / "broken"
    shutil.copytree(comparison, broken)
    trial = broken / "champions" / "single-a-F2" / "trial-1.json"
    doc = json.loads(trial.read_text())
    doc["sigma"] = 0.5
    trial.write_text(json.dumps(doc))
    assert main([str(broken), str(champions), "--history", str(tmp_path / "new")]) == 2
    err = capsys.readouterr().err
    assert str(trial) in err and "its index records" in err

    trial.write_text("{")
    with pytest.raises(ShipError, match="trial-1.json"):
        ship(broken, champions, tmp_path / "new")
    (broken / "summary.json").unlink()
    with pytest.raises(ShipError, match="summary.json is missing"):
        ship(broken, champions, tmp_path / "new")

    assert sorted(p.name for p in champions.iterdir()) == before and not (tmp_path / "new").exists()
    assert not list(tmp_path.glob(".champions.shipping"))
