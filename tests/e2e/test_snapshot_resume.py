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
    return subprocess.Popen([sys.executable, "-m", "api.cli", "coordinator", "--database-url", url, "--workers", "1",
                             "--lease-seconds", "1.5", "--exit-when-idle"], cwd=ROOT,
                            env=dict(os.environ, PYTHONPATH=str(ROOT)), stdout=log, stderr=subprocess.STDOUT,
                            start_new_session=True)


@pytest.mark.slow
def test_a_snapshot_resumes_to_the_uninterrupted_result(tmp_path):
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
        snapshot(folder)
        restored = tmp_path / "restored"
        restored.mkdir()
        shutil.copy(folder / SNAPSHOT, restored / "comparison.db")
        url2 = f"sqlite:///{restored / 'comparison.db'}"
        again = sqlite_repository(url2)
        assert again.candidates(run.id, SPEC.experiment, done_at_kill) == []  # dropped
        time.sleep(1.6)  # the killed coordinator's lease runs out
        _coordinator(url2, log).wait(timeout=300)
    final = again.get_run(run.id)
    assert final.status == SUCCEEDED, (tmp_path / "coordinator.log").read_text()[-3000:]
    reference = run_experiment(SPEC, LocalEvaluator())[SPEC.experiment]
    stored = artefact_from(again.artefact(again.champion_of(run.id, SPEC.experiment).artefact_sha256))
    assert np.array_equal(stored.genome, reference.champion.genome)
    got = [g.metrics["best"] for g in again.generations(run.id)]
    assert got == [r.best for r in reference.history]
