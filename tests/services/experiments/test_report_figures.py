"""The comparison's figures and per-trial table: every trial's value shown, the ablation's arm on its
variants' trials, every trial's curve."""

import numpy as np
import pytest
from PIL import Image

from services.experiments.paper_comparison import figures, report, rows

RULE_F2 = "rule allocation over composite-F2's leaves"
VARIANT = "composite-F2+generations=30"
RULE_VARIANT = f"rule allocation over {VARIANT}'s leaves"


def _trial(t, collected, unpacked, rule=None):
    row = {"trial": t, "collected": collected, "unpacked": unpacked}
    if rule is not None:
        row.update(rule_collected=rule[0], rule_unpacked=rule[1])
    return row


def _row(trials, prefix=""):
    def mean_sd(key):
        v = [t[prefix + key] for t in trials]
        return [float(np.mean(v)), float(np.std(v, ddof=1))]

    return {"trials": trials, "collected": mean_sd("collected"), "unpacked": mean_sd("unpacked")}


def _kind(experiment, base, variant=""):
    top = "allocation" if experiment == "composite" else experiment
    return {"experiment": experiment, "fitness": "F2", "top": top, "variant_of": base if variant else None}


@pytest.fixture
def summary():
    composite = [_trial(t, 10.0 + t, 0.5 * t, rule=(20.0 - t, 1.0)) for t in range(4)]
    single = [_trial(t, 9.0 + 0.1 * t, 0.0) for t in range(4)]
    variant = [_trial(t, 5.0 + t, 0.0, rule=(7.0, 0.25)) for t in range(2)]
    return {
        "first_seed": 3000,
        "table": {
            "composite-F2": _row(composite),
            RULE_F2: _row(composite, "rule_"),
            "single-a-F2": _row(single),
            VARIANT: _row(variant),
            RULE_VARIANT: _row(variant, "rule_"),
            "scripted reference": {"collected": [40.0, 5.0], "unpacked": [4.5, 0.5]},
        },
        "arm_kinds": {
            "composite-F2": _kind("composite", "composite-F2"),
            "single-a-F2": _kind("single-a", "single-a-F2"),
            VARIANT: _kind("composite", "composite-F2", "generations=30"),
        },
    }


def test_results_show_every_trial_and_leave_the_variants_to_the_ablation(summary):
    bars = {b.label: b for b in figures.result_bars(summary)}
    rule = "rule over composite-F2's leaves"
    assert list(bars) == ["composite-F2", rule, "single-a-F2", "scripted reference"]
    assert bars["composite-F2"].points["collected"] == [10.0, 11.0, 12.0, 13.0]
    assert bars[rule].points["collected"] == [20.0, 19.0, 18.0, 17.0]  # the rule's own values, not the arm's
    assert bars["scripted reference"].points["collected"] == []
    assert bars["composite-F2"].paper == (25.64, 2.62) and bars["single-a-F2"].paper == (10.0, 0.0)


def test_the_ablation_shows_its_arm_on_the_variants_trials_alone(summary):
    bars = figures.ablation_bars(summary)
    assert [b.label for b in bars] == [
        "composite-F2, trials 0, 1",
        "rule over composite-F2's leaves, trials 0, 1",
        VARIANT,
        f"rule over {VARIANT}'s leaves",
    ]
    base = bars[0]
    assert base.points["collected"] == [10.0, 11.0]
    assert base.mean_sd["collected"] == pytest.approx((10.5, np.std([10.0, 11.0], ddof=1)))
    assert base.paper is None  # the paper's mean is over its ten trials, not these
    assert bars[3].points["unpacked"] == [0.25, 0.25]


def test_no_ablation_without_variants(summary):
    for name in (VARIANT, RULE_VARIANT):
        del summary["table"][name]
    assert figures.ablation_bars(summary) == []


def test_figures_are_written_with_every_trials_curve(summary, tmp_path):
    histories = {
        ("composite-F2", t): [{"stage": "exploration", "best": float(g + t)} for g in range(5 + t)]
        + [{"stage": "allocation", "best": float(2 * g)} for g in range(4)]
        for t in range(4)
    }
    histories[("single-a-F2", 0)] = [{"stage": "single-a", "best": None if g == 0 else float(g)} for g in range(6)]
    written = figures.render_figures(summary, histories, tmp_path)
    assert written == ["fitness.png", "subtasks.png", "results.png", "ablation.png"]
    for name in written:
        assert Image.open(tmp_path / name).size[0] >= 600, name
    series = figures.trial_series(histories, "composite-F2", "exploration")
    assert [len(s) for s in series] == [5, 6, 7, 8]  # every trial at its own length
    assert np.isnan(figures.trial_series(histories, "single-a-F2", "single-a")[0][0])


def test_the_per_trial_table_has_every_value_the_median_and_the_seeds(summary):
    text = report._per_trial_section(summary)
    assert "| composite-F2 | collected | 4 (3000–3003) | 10.00, 11.00, 12.00, 13.00 | 11.50 | 11.50 ± 1.29 |" in text
    assert f"| {RULE_VARIANT} | unpacked | 2 (3000, 3001) | 0.25, 0.25 | 0.25 | 0.25 ± 0.00 |" in text
    assert "scripted reference" not in text  # not made of trials


def test_an_arm_within_its_variants_trials_keeps_its_row_and_one_outside_them_has_no_bar(summary):
    table = summary["table"]
    for name in ("composite-F2", RULE_F2):
        table[name]["trials"] = table[name]["trials"][:2]  # trials 0 and 1, inside the variant's 0 and 1
    table[VARIANT]["trials"].append(_trial(2, 9.0, 0.0, rule=(7.0, 0.25)))
    bars = figures.ablation_bars(summary)
    assert bars[0].label == "composite-F2" and bars[0].mean_sd["collected"] == tuple(table["composite-F2"]["collected"])
    for t in table[VARIANT]["trials"] + table[RULE_VARIANT]["trials"]:
        t["trial"] += 5  # the variant on trials 5-7, which its arm never ran
    assert [b.label for b in figures.ablation_bars(summary)] == [VARIANT, f"rule over {VARIANT}'s leaves"]


def test_trials_without_their_number_are_numbered_by_place_and_a_baselines_seeds_are_not_guessed(summary):
    row = summary["table"]["single-a-F2"]
    for t in row["trials"]:
        del t["trial"]
    assert [n for n, _ in rows.trials(summary, "single-a-F2")] == [0, 1, 2, 3]
    assert rows.seeds(summary, "single-a-F2") == [3000, 3001, 3002, 3003]
    row["baseline"] = "elsewhere"
    assert rows.seeds(summary, "single-a-F2") is None
    assert "| single-a-F2 (baseline) | collected | 4 (trials 0, 1, 2, 3) |" in report._per_trial_section(summary)
    for n, t in enumerate(row["trials"]):
        t["seed"] = 7000 + 2 * n  # recorded with the trial: shown as recorded
    assert "| single-a-F2 (baseline) | collected | 4 (7000, 7002, 7004, 7006) |" in report._per_trial_section(summary)


def test_a_documents_arm_with_a_plus_in_its_name_is_no_variant(summary):
    summary["table"]["my+arm"] = summary["table"].pop(VARIANT)
    summary["arm_kinds"]["my+arm"] = _kind("composite", "my+arm")
    assert not rows.is_variant(summary, "my+arm") and rows.base_of(summary, rows.rule_row("my+arm")) is None
    assert rows.base_of({"table": {}}, "composite-F2+x=1") == "composite-F2"  # an older summary: by the name


def _test_row(against, metric, p_holm, a12):
    return {
        "arm": "composite-F2",
        "against": against,
        "metric": metric,
        "trials": [8, 8],
        "bootstrap": {"difference": 1.5, "low": 0.5, "high": 2.5},
        "p_holm": p_holm,
        "a12": a12,
        "holds": p_holm < 0.05 and a12 > 0.5,
    }


def test_what_the_numbers_say_claims_only_what_the_trial_tests_show(summary):
    summary["trial_tests"] = [
        _test_row("single-a-F2", "collected", 0.004, 0.91),
        _test_row("single-a-F2", "unpacked", 0.2, 0.7),
    ]
    text = report._what_the_numbers_say(summary)
    assert (
        "collected: difference of the means +1.50 over 8 against 8 trials, adjusted p = 0.004, A₁₂ = 0.91: **shown**"
        in text
    )
    assert "unpacked" in text and "p = 0.2, A₁₂ = 0.70: not shown" in text
    assert "1 of the 2 comparisons are shown" in text
    summary["trial_tests"] = []
    text = report._what_the_numbers_say(summary)
    assert "Means only" in text and "shown" not in text and "holds" not in text


def test_the_papers_value_is_given_to_the_papers_arms_alone_in_the_figure_and_the_readme(summary, tmp_path):
    # a document's arm named like a single arm, but composite: the paper reports nothing of it
    summary["table"]["single-ish-F2"] = summary["table"]["composite-F2"]
    summary["arm_kinds"]["single-ish-F2"] = _kind("composite", "single-ish-F2")
    values = {name: rows.paper_value(summary, name) for name in summary["table"]}
    assert values == {
        "composite-F2": (25.64, 2.62),
        RULE_F2: None,
        "single-a-F2": (10.0, 0.0),
        VARIANT: None,
        RULE_VARIANT: None,
        "scripted reference": None,
        "single-ish-F2": None,
    }
    assert {b.label: b.paper for b in figures.result_bars(summary)}["single-ish-F2"] is None
    summary.update(report_layouts=[1, 2], report_steps=100, preset="small", trials=4)
    lines = report._table_rows(summary)
    assert "| single-a-F2 | 4 | 9.15 ± 0.13 | 0.00 ± 0.00 | about 10 | 0 |" in lines
    assert "| composite-F2 | 4 | 11.50 ± 1.29 | 0.75 ± 0.65 | 25.64 | 2.62 |" in lines
    assert "| single-ish-F2 | 4 | 11.50 ± 1.29 | 0.75 ± 0.65 | – | – |" in lines
