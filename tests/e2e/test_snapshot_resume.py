"""A comparison folder committed as a snapshot resumes to the uninterrupted result: a coordinator is killed
mid-run, the database is snapshotted (online backup, the candidates dropped, vacuumed), and a coordinator on
the snapshot alone ends with the champion and history an uninterrupted run gives."""

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from services.experiments.paper_comparison.snapshot import SNAPSHOT, snapshot
from services.run.checkpoint import artefact_from
from services.run.evaluators import LocalEvaluator
from services.run.experiment import ExperimentSpec
from services.run.pipeline import run_experiment
from services.run.submit import submit
from storage.records import SUCCEEDED
from tests.helpers import sqlite_repository

ROOT = Path(__file__).resolve().parents[2]
SPEC = ExperimentSpec.make("single-b", "F2", "smoke", 31, {"generations": 8, "lam": 4, "steps_full": 300})


def _coordinator(url: str, log) -> subprocess.Popen:
    return subprocess.Popen(
        [
            sys.executable,
            "-m",
            "api.cli",
            "coordinator",
            "--database-url",
            url,
            "--workers",
            "1",
            "--lease-seconds",
            "1.5",
            "--exit-when-idle",
        ],
        cwd=ROOT,
        env=dict(os.environ, PYTHONPATH=str(ROOT)),
        stdout=log,
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )


@pytest.mark.slow
@pytest.mark.parametrize("lean", [False, True])
def test_a_snapshot_resumes_to_the_uninterrupted_result(tmp_path, lean):
    folder = tmp_path / "comparison"
    folder.mkdir()
    url = f"sqlite:///{folder / 'comparison.db'}"
    repo = sqlite_repository(url)
    run = submit(repo, SPEC)
    with (tmp_path / "coordinator.log").open("w") as log:
        proc = _coordinator(url, log)
        deadline = time.monotonic() + 120
        while repo.get_run(run.id).generations_done < 3 and time.monotonic() < deadline:
            time.sleep(0.05)
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
        done_at_kill = repo.get_run(run.id).generations_done
        assert 3 <= done_at_kill < 8
        snapshot(folder, lean=lean)
        restored = tmp_path / "restored"
        restored.mkdir()
        shutil.copy(folder / SNAPSHOT, restored / "comparison.db")
        url2 = f"sqlite:///{restored / 'comparison.db'}"
        again = sqlite_repository(url2)
        assert again.candidates(run.id, SPEC.experiment, done_at_kill) == []  # dropped
        states = [g.state["document"] for g in again.generations(run.id)]
        assert all(states) if not lean else (all(s == b"" for s in states[:-1]) and states[-1])
        time.sleep(1.6)  # the killed coordinator's lease runs out
        _coordinator(url2, log).wait(timeout=300)
    final = again.get_run(run.id)
    assert final.status == SUCCEEDED, (tmp_path / "coordinator.log").read_text()[-3000:]
    reference = run_experiment(SPEC, LocalEvaluator())[SPEC.experiment]
    stored = artefact_from(again.artefact(again.champion_of(run.id, SPEC.experiment).artefact_sha256))
    assert np.array_equal(stored.genome, reference.champion.genome)
    got = [g.metrics["best"] for g in again.generations(run.id)]
    assert got == [r.best for r in reference.history]


def test_a_committed_database_is_made_lean_in_place_and_keeps_what_a_report_reads(tmp_path):
    folder = tmp_path / "done"
    folder.mkdir()
    url = f"sqlite:///{folder / 'comparison.db'}"
    repo = sqlite_repository(url)
    spec = ExperimentSpec.make("composite", "F2", "smoke", 5, {"steps_subtask": 40, "steps_full": 40, "generations": 3})
    run = submit(repo, spec)
    from services.run.coordinator import Coordinator

    coordinator = Coordinator(repo, LocalEvaluator(), poll_seconds=0.05)
    coordinator.serve(exit_when_idle=True)
    coordinator.join()
    before = [(g.stage, g.index, g.metrics) for g in repo.generations(run.id)]
    champions = {s: repo.champion_of(run.id, s).artefact_sha256 for s in ("exploration", "allocation")}
    last = {g.stage: g.state for g in repo.generations(run.id)}
    repo.engine.dispose()
    size = sum(p.stat().st_size for p in folder.glob("comparison.db*"))  # the WAL may hold most of it
    snapshot(folder, lean=True, in_place=True)
    assert not (folder / "comparison.db-wal").exists() and not (folder / SNAPSHOT).exists()
    assert (folder / "comparison.db").stat().st_size < size
    again = sqlite_repository(url)
    assert [(g.stage, g.index, g.metrics) for g in again.generations(run.id)] == before
    assert {s: again.champion_of(run.id, s).artefact_sha256 for s in champions} == champions
    assert {g.stage: g.state for g in again.generations(run.id) if g.state["document"]} == last
