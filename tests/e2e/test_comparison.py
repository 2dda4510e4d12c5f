"""``swarmevo experiment paper-comparison``: the report, and resuming after an interruption."""

import json
import signal
import subprocess
import time

import pytest

from tests.e2e.processes import BIN, Processes, environment, wait_until

ARGS = [
    "experiment",
    "paper-comparison",
    "--preset",
    "smoke",
    "--trials",
    "2",
    "--fitness",
    "F2",
    "--workers",
    "1",
    "--report-layouts",
    "2",
    "--report-steps",
    "150",
]


@pytest.mark.slow
def test_interrupted_comparison_resumes_and_reports(tmp_path):
    procs = Processes(tmp_path)
    out = tmp_path / "cmp"
    try:
        first = procs.start("first", [str(BIN / "swarmevo"), *ARGS, "--out", str(out)])
        wait_until(lambda: "queued single-b-F2-trial1" in procs.log("first"), 60, 0.2, "the runs to be queued")
        time.sleep(4)  # into the runs
        assert first.poll() is None
        procs.kill("first", signal.SIGKILL)
        again = procs.start("again", [str(BIN / "swarmevo"), *ARGS, "--out", str(out)])
        assert again.wait(timeout=600) == 0, procs.log("again")
    finally:
        procs.stop()
    assert "queued" not in procs.log("again")  # nothing submitted twice: the runs were resumed
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary["table"]) == {
        "composite-F2",
        "single-a-F2",
        "single-b-F2",
        "scripted reference",
        "rule allocation over composite-F2's leaves",
    }
    assert len(summary["table"]["composite-F2"]["trials"]) == 2
    readme = (out / "README.md").read_text()
    assert "| composite-F2 |" in readme and "hours on 64 workers" in readme
    for png in ("fitness.png", "subtasks.png", "results.png", "snapshots.png"):
        assert (out / png).stat().st_size > 2000, png
    # composite against each single arm, per metric, over every trial's per-layout results
    tests = {(r["against"], r["metric"]) for r in summary["significance"]}
    assert tests == {(s, m) for s in ("single-a-F2", "single-b-F2") for m in ("collected", "unpacked")}
    assert all(
        r["mann_whitney"]["n"] == [4, 4] and 0.0 <= r["mann_whitney"]["p"] <= 1.0 for r in summary["significance"]
    )
    assert "## Composite against the single arms" in readme and "## The evolved arbitrators' use" in readme
    # the primary tests are over trials (2 against 2 here: exact p at least 1/3), Holm-corrected
    assert {(r["against"], r["metric"]) for r in summary["trial_tests"]} == tests
    assert all(
        r["trials"] == [2, 2] and r["mann_whitney"]["splits"] == 6 and r["p_holm"] >= r["mann_whitney"]["p"]
        for r in summary["trial_tests"]
    )
    assert "over trials" in readme and "## Per layout (secondary" in readme
    # every trial's champion is shipped, with its run, seed and held-out fitness
    for arm in ("composite-F2", "single-a-F2", "single-b-F2"):
        index = json.loads((out / "champions" / arm / "index.json").read_text())
        assert sorted(index) == ["trial-0", "trial-1"] and index["trial-1"]["seed"] == 1001
        assert all((out / "champions" / arm / e["file"]).is_file() for e in index.values())
    for trial in summary["table"]["composite-F2"]["trials"]:
        assert len(trial["shares_by_window"]) == 1 and abs(sum(trial["subtask_shares"]) - 1.0) < 1e-3
    # every arm's champion is shipped, and a user can simulate it
    assert set(summary["champions"]) == {"composite-F2", "single-a-F2", "single-b-F2"}
    champion = out / summary["champions"]["composite-F2"]["file"]
    sim = subprocess.run(
        [
            str(BIN / "swarmevo"),
            "simulate",
            "--controller",
            str(champion),
            "--seed",
            str(summary["report_layouts"][0]),
            "--steps",
            "150",
            "--json",
        ],
        capture_output=True,
        text=True,
        env=environment(),
        timeout=300,
    )
    assert sim.returncode == 0, sim.stderr
    assert json.loads(sim.stdout)["steps"] == 150
