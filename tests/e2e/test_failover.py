"""Two api replicas and two coordinators on one PostgreSQL database, as the compose profile ``postgres`` runs
them (here as plain processes on loopback): a run submitted through one replica is at once in the other's
answers; the coordinator that holds it is frozen (SIGSTOP) past its lease, the other takes it over, and the
frozen one, thawed, finds its lease lost and writes nothing; the run ends exactly as an uninterrupted one,
both replicas give the same answers, and 200 submissions at once through both replicas are all stored.
(A coordinator killed mid-run on PostgreSQL: tests/e2e/test_crash_resume.py and test_containers.py.)"""

from __future__ import annotations

import os
import signal
from concurrent.futures import ThreadPoolExecutor

import httpx
import numpy as np
import pytest

from services.run.checkpoint import artefact_from
from services.run.evaluators import LocalEvaluator
from services.run.experiment import ExperimentSpec
from services.run.pipeline import run_experiment
from storage.door import open_repository
from tests.e2e.processes import BIN, Processes, api_healthy, free_port, wait_until

pytestmark = [pytest.mark.slow, pytest.mark.postgres]
OVERRIDES = {"generations": 6, "lam": 5, "steps_subtask": 300, "steps_full": 400}
SPEC = ExperimentSpec.make("composite", "F2", "smoke", 23, OVERRIDES)


def test_a_second_coordinator_takes_over_from_a_frozen_one_and_both_replicas_agree(tmp_path, postgres):
    url = postgres()
    procs = Processes(tmp_path)
    try:
        bases = []
        for name in ("api-1", "api-2"):
            port = free_port()
            procs.start(name, [str(BIN / "swarmevo"), "api", "--database-url", url, "--port", str(port)])
            bases.append(f"http://127.0.0.1:{port}/api/v1")
        for base in bases:
            wait_until(lambda base=base: api_healthy(base), 90, 0.25, "an api replica")
        assert httpx.get(f"{bases[1]}/health").json()["database"] == "postgresql"

        one, two = bases
        assert httpx.get(f"{two}/runs").json()["count"] == 0  # the second replica has this answer kept now
        body = {"experiment": "composite", "fitness": "F2", "preset": "smoke", "seed": 23, "overrides": OVERRIDES}
        run = httpx.post(f"{one}/runs", json=body).json()
        listed = httpx.get(f"{two}/runs").json()  # and the first replica's commit is in its next one
        assert [r["id"] for r in listed["data"]] == [run["id"]] and listed["data"][0]["status"] == "QUEUED"

        coordinator = [
            str(BIN / "swarmevo"),
            "coordinator",
            "--database-url",
            url,
            "--workers",
            "1",
            "--lease-seconds",
            "3",
        ]
        procs.start("coordinator-1", coordinator)
        state = lambda: httpx.get(f"{two}/runs/{run['id']}", timeout=5).json()  # noqa: E731
        wait_until(lambda: state()["generation"] >= 2, 300, 0.2, "the first coordinator's generations")
        procs.start("coordinator-2", coordinator)  # waits: the run is under the first one's lease
        wait_until(lambda: "coordinator " in procs.log("coordinator-2"), 60, 0.2, "the second coordinator")
        frozen = procs.procs["coordinator-1"]
        os.killpg(frozen.pid, signal.SIGSTOP)  # frozen mid-run, well past its 3 s lease
        frozen_at = state()["generation"]
        assert frozen_at < state()["generations_total"]
        wait_until(lambda: state()["generation"] >= frozen_at + 2, 300, 0.3, "the second coordinator's generations")
        os.killpg(frozen.pid, signal.SIGCONT)  # thawed while the second one holds the run
        wait_until(lambda: "lease lost" in procs.log("coordinator-1"), 120, 0.3, "the thawed one to give up")

        final = wait_until(
            lambda: (lambda r: r if r["status"] in ("SUCCEEDED", "FAILED", "CANCELLED") else None)(state()),
            600,
            0.5,
            "the run, taken over",
        )
        assert final["status"] == "SUCCEEDED", procs.log("coordinator-2")[-3000:]
        assert f"run {run['id']} succeeded" in procs.log("coordinator-2")  # the second one finished it
        assert f"run {run['id']} succeeded" not in procs.log("coordinator-1")

        # exactly the uninterrupted result: the same champions, every generation once
        repo = open_repository(url, check=False)
        try:
            reference = run_experiment(SPEC, LocalEvaluator())
            rows = repo.generations(run["id"])
            assert [g.seq for g in rows] == list(range(len(rows)))
            for stage, outcome in reference.items():
                assert [g.index for g in rows if g.stage == stage] == list(range(len(outcome.history)))
                stored = artefact_from(repo.artefact(repo.champion_of(run["id"], stage).artefact_sha256))
                assert np.array_equal(stored.genome, outcome.champion.genome), stage
        finally:
            repo.engine.dispose()

        # 200 submissions at once, through both replicas (the coordinators stopped first: none of them runs)
        procs.kill("coordinator-1")
        procs.kill("coordinator-2")
        with ThreadPoolExecutor(20) as pool:
            answers = list(
                pool.map(
                    lambda i: httpx.post(f"{bases[i % 2]}/runs", json={**body, "seed": 1000 + i}, timeout=60),
                    range(200),
                )
            )
        assert [a.status_code for a in answers] == [201] * 200
        made = {a.json()["id"] for a in answers}
        assert len(made) == 200
        for base in bases:
            listed = httpx.get(f"{base}/runs", params={"status": "QUEUED", "limit": 500}).json()
            assert listed["count"] == 200 and {r["id"] for r in listed["data"]} == made

        def timeless(answer):  # a heartbeat's age is the time of the request
            if isinstance(answer, dict):
                return {k: timeless(v) for k, v in answer.items() if k != "heartbeat_age_seconds"}
            return [timeless(v) for v in answer] if isinstance(answer, list) else answer

        for path in (f"/runs/{run['id']}", "/runs", "/champions", f"/runs/{run['id']}/generations"):
            a, b = httpx.get(f"{one}{path}").json(), httpx.get(f"{two}{path}").json()
            assert timeless(a) == timeless(b), path
    finally:
        procs.stop()
