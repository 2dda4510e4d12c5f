"""Kill the coordinator with SIGKILL several times during one run; the run must end exactly as an
uninterrupted one with the same seed: the same champion genomes, the same history, no generation lost or
duplicated."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from services.run.checkpoint import artefact_from
from services.run.evaluators import LocalEvaluator
from services.run.experiment import ExperimentSpec
from services.run.pipeline import run_experiment
from services.run.submit import submit
from storage.records import SUCCEEDED
from tests.helpers import sqlite_repository

ROOT = Path(__file__).resolve().parents[2]


def _spec(strategy: str) -> ExperimentSpec:
    return ExperimentSpec.make(
        "composite",
        "F2",
        "smoke",
        21,
        {"generations": 6, "lam": 5, "steps_subtask": 300, "steps_full": 400, "strategy": strategy},
    )


TIMING = ("seconds", "evals_per_second")


def _coordinator(url: str, log) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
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
        env=env,
        stdout=log,
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )


@pytest.mark.slow
@pytest.mark.parametrize(
    "strategy, backend",
    [("mu-lambda", "sqlite"), ("cma", "sqlite"), pytest.param("mu-lambda", "postgres", marks=pytest.mark.postgres)],
)
def test_sigkilled_coordinator_resumes_to_the_uninterrupted_result(tmp_path, strategy, backend, request):
    SPEC = _spec(strategy)
    url = request.getfixturevalue("postgres")() if backend == "postgres" else f"sqlite:///{tmp_path / 'runs.db'}"
    repo = sqlite_repository(url)
    run = submit(repo, SPEC)
    rng = np.random.default_rng(7)
    kills = 0
    progress_at_kill = []
    with (tmp_path / "coordinator.log").open("w") as log:
        for _attempt in range(12):
            proc = _coordinator(url, log)
            if kills < 4:
                # Wait until this coordinator has committed new work, then kill it at an arbitrary moment
                # of the next generation (mid-evaluation, mid-write, or between the two).
                before = repo.get_run(run.id).generations_done
                deadline = time.monotonic() + 120
                while repo.get_run(run.id).generations_done == before and time.monotonic() < deadline:
                    time.sleep(0.05)
                time.sleep(rng.uniform(0.0, 0.6))
                if proc.poll() is None:
                    os.killpg(proc.pid, signal.SIGKILL)
                    proc.wait()
                    kills += 1
                    progress_at_kill.append(repo.get_run(run.id).generations_done)
                    continue
            proc.wait(timeout=300)
            if repo.get_run(run.id).status == SUCCEEDED:
                break
    final = repo.get_run(run.id)
    assert final.status == SUCCEEDED, (tmp_path / "coordinator.log").read_text()[-3000:]
    assert kills >= 3, progress_at_kill
    assert len(set(progress_at_kill)) > 1  # the kills landed at different points of the run

    reference = run_experiment(SPEC, LocalEvaluator())
    rows = repo.generations(run.id)
    assert [g.seq for g in rows] == list(range(len(rows)))
    for stage, outcome in reference.items():
        indices = [g.index for g in rows if g.stage == stage]
        assert indices == list(range(SPEC.resolved().composite.generations))  # none lost, none twice
        stored = artefact_from(repo.artefact(repo.champion_of(run.id, stage).artefact_sha256))
        assert np.array_equal(stored.genome, outcome.champion.genome), stage
        assert stored.provenance["heldout"] == outcome.heldout
        got = [{k: v for k, v in g.metrics.items() if k not in TIMING} for g in rows if g.stage == stage]
        want = [{k: v for k, v in r.as_dict().items() if k not in TIMING} for r in outcome.history]
        assert got == want, stage
    assert final.world_steps_done == final.world_steps_total
