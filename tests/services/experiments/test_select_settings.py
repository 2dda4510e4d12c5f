"""The protocol's selection rule: the best mean collected over the tuning trials, ties to unpacked, then to
the cheaper setting, then to the preset; nothing is chosen before every setting is done."""

import json

import pytest

from services.experiments.paper_comparison.select import choose, write_settings
from services.experiments.paper_comparison.settings_files import load_arm_settings
from worker.errors import ConfigError

OVERRIDES = {
    "P": {},
    "A": {"allocation_lam": 100, "allocation_episodes": 1},
    "LA": {"generations": 30, "allocation_generations": 17, "allocation_lam": 100, "allocation_episodes": 1},
    "G40": {"mu": 10, "lam": 60, "generations": 40},
    "E1": {"episodes": 1, "generations": 40},
}


def _folder(tuning, arm, setting, trials):
    folder = tuning / f"{arm}-{setting}"
    folder.mkdir(parents=True)
    summary = {
        "preset": "small",
        "overrides": OVERRIDES[setting],
        "table": {arm: {"trials": [{"collected": c, "unpacked": u} for c, u in trials]}},
    }
    (folder / "summary.json").write_text(json.dumps(summary))


def test_the_rule_picks_by_collected_then_unpacked_then_cost_then_the_preset(tmp_path):
    tuning = tmp_path / "tuning"
    # composite: A and LA tie on collected to two decimals; A unpacks more
    _folder(tuning, "composite-F2", "P", [(9.35, 0.0), (4.05, 0.5)])
    _folder(tuning, "composite-F2", "A", [(12.0, 1.0), (12.0, 1.0)])
    _folder(tuning, "composite-F2", "LA", [(12.004, 0.5), (12.0, 0.5)])
    # single-a: all tie on both; G40 is the cheapest (29.46·10⁶ against 30.06·10⁶)
    for s in ("P", "G40", "E1"):
        _folder(tuning, "single-a-F2", s, [(10.0, 0.0), (9.0, 0.0)])
    # single-b: P and E1 tie and cost the same, G40 is worse: P wins the last tie
    _folder(tuning, "single-b-F2", "P", [(9.0, 0.0), (9.0, 0.0)])
    _folder(tuning, "single-b-F2", "E1", [(9.0, 0.0), (9.0, 0.0)])
    _folder(tuning, "single-b-F2", "G40", [(8.0, 0.0), (9.0, 0.0)])
    chosen = choose(tuning)
    assert {arm: best.setting for arm, (best, _) in chosen.items()} == {
        "composite-F2": "A",
        "single-a-F2": "G40",
        "single-b-F2": "P",
    }

    settings = tmp_path / "settings"
    write_settings(chosen, settings, "PROTOCOL.md")
    frozen = load_arm_settings(settings, ["composite-F1", "composite-F2", "single-a-F2", "single-b-F2"], "small")
    assert frozen["composite-F1"].overrides == frozen["composite-F2"].overrides == OVERRIDES["A"]
    assert frozen["single-a-F2"].setting == "G40" and frozen["single-b-F2"].overrides == {}
    record = json.loads((settings / "composite-F2.json").read_text())["tuning"]
    assert [r["setting"] for r in record] == ["P", "A", "LA"] and record[0]["mean_collected"] == 6.7
    assert json.loads((settings / "composite-F1.json").read_text())["shares_the_setting_of"] == "composite-F2"


def test_nothing_is_chosen_while_a_setting_is_unfinished(tmp_path):
    tuning = tmp_path / "tuning"
    _folder(tuning, "composite-F2", "P", [(9.35, 0.0), (4.05, 0.5)])
    with pytest.raises(ConfigError, match=r"unfinished: \['composite-F2-A', 'composite-F2-LA', 'single-a-F2-P'"):
        choose(tuning)


def test_the_ablation_takes_the_frozen_setting_apart_one_change_at_a_time():
    from services.experiments.paper_comparison.select import ablation_variants

    assert ablation_variants({}, "small") == {}
    assert ablation_variants(OVERRIDES["A"], "small") == {
        "allocation_episodes=1": {"allocation_episodes": 1},
        "allocation_lam=100": {"allocation_lam": 100},
    }
    la = ablation_variants(OVERRIDES["LA"], "small")
    # in LA, generations=30 changed the leaves only (the arbitrator's stage had its own 17): alone, it keeps
    # the arbitrator's stage at the preset's 20
    assert la["generations=30"] == {"generations": 30, "allocation_generations": 20}
    assert la["allocation_generations=17"] == {"allocation_generations": 17} and len(la) == 4
    # a budget key without its arbitrator's counterpart changed both, and does alone
    assert ablation_variants({"lam": 40}, "small") == {"lam=40": {"lam": 40}}


def test_a_setting_with_a_cancelled_trial_is_not_done(tmp_path):
    tuning = tmp_path / "tuning"
    for arm, settings in (
        ("composite-F2", ("P", "A", "LA")),
        ("single-a-F2", ("P", "G40", "E1")),
        ("single-b-F2", ("P", "G40", "E1")),
    ):
        for s in settings:
            _folder(tuning, arm, s, [(9.0, 0.0), (9.0, 0.0)])
    path = tuning / "single-b-F2-E1" / "summary.json"
    summary = json.loads(path.read_text())
    summary.update(trials=2, left_out=["single-b-F2-trial1"])
    summary["table"]["single-b-F2"]["trials"] = summary["table"]["single-b-F2"]["trials"][:1]
    path.write_text(json.dumps(summary))
    with pytest.raises(ConfigError, match=r"unfinished: \['single-b-F2-E1'\]"):
        choose(tuning)
