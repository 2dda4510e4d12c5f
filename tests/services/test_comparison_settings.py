"""The comparison's arms and overrides: a subset of arms, settings kept by the folder, errors that name the field."""

import json

import pytest

from services.comparison import run_comparison
from storage.engine import make_engine
from storage.repository import SqlRepository
from worker.errors import ConfigError

TINY = {"generations": 1, "lam": 2, "mu": 1, "steps_subtask": 40, "steps_full": 40, "heldout": 1,
        "collision_weight": 0.5}


def _run(out, **kw):
    args = dict(preset="smoke", trials=1, out=out, workers=1, fitness=("F2",), log=lambda m: None,
                report_layouts=1, report_steps=40, arms=("composite-F2",), overrides=TINY)
    args.update(kw)
    return run_comparison(**args)


def test_one_arm_with_overrides_is_run_and_reported_with_them(tmp_path):
    summary = _run(tmp_path)
    assert set(summary["table"]) == {"composite-F2", "scripted reference"}
    assert summary["overrides"] == TINY and summary["wall_seconds"] > 0
    readme = (tmp_path / "README.md").read_text()
    assert "--arms composite-F2" in readme and "--set collision_weight=0.5" in readme
    assert json.loads((tmp_path / "summary.json").read_text())["arms"] == ["composite-F2"]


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
