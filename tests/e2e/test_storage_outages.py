"""A busy or full disk never kills the service: a real ``swarmevo serve`` whose run meets a write lock held by
another process for longer than the coordinator's busy timeout, and a real full filesystem (a tmpfs filled
to the last byte). While it lasts, /health and submissions answer 503 naming the cause, with Retry-After;
when it is over, the run goes on and ends exactly as an uninterrupted run with the same seed, and nothing
that was stored before changed."""

from __future__ import annotations

import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import httpx
import numpy as np
import pytest

from services.run.checkpoint import artefact_from
from services.run.evaluators import LocalEvaluator
from services.run.experiment import ExperimentSpec
from services.run.pipeline import run_experiment
from tests.e2e.processes import BIN, Processes, api_healthy, environment, free_port, wait_until

OVERRIDES = {"generations": 8, "lam": 4, "mu": 2, "steps_full": 300, "heldout": 2}
RUN = {"experiment": "single-b", "fitness": "F2", "preset": "smoke", "seed": 5, "overrides": OVERRIDES}
HOLDER = """
import sqlite3, sys, time
conn = sqlite3.connect(sys.argv[1], isolation_level=None, timeout=60)
conn.execute("BEGIN IMMEDIATE")
print("locked", flush=True)
time.sleep(float(sys.argv[2]))
conn.execute("ROLLBACK")
conn.close()
"""


def _stored(path: Path) -> dict:
    """Every committed generation of every run, as a fresh process reads them."""
    conn = sqlite3.connect(f"file:{path}?mode=ro", uri=True, timeout=30)
    try:
        assert conn.execute("pragma quick_check").fetchone()[0] == "ok"
        rows = conn.execute('select run_id, stage, "index", metrics, state from generations').fetchall()
    finally:
        conn.close()
    return {tuple(r[:3]): r[3:] for r in rows}


def _uninterrupted_champion():
    spec = ExperimentSpec.make(RUN["experiment"], RUN["fitness"], RUN["preset"], RUN["seed"], OVERRIDES)
    return run_experiment(spec, LocalEvaluator())[RUN["experiment"]].champion


def _serve(procs: Processes, url: str, name: str) -> str:
    port = free_port()
    env = environment(SWARMEVO_BUSY_TIMEOUT_SECONDS="1", SWARMEVO_LEASE_SECONDS="3")
    procs.start(
        name, [str(BIN / "swarmevo"), "serve", "--database-url", url, "--port", str(port), "--workers", "1"], env=env
    )
    base = f"http://127.0.0.1:{port}/api/v1"
    wait_until(lambda: api_healthy(base), 90, 0.25, "the service")
    return base


def _degraded(base: str, word: str) -> str | None:
    r = httpx.get(f"{base}/health", timeout=10)
    if r.status_code == 503 and word in r.json()["detail"]:
        assert r.headers.get("retry-after"), r.headers
        return r.json()["detail"]
    return None


def _finish_and_compare(base: str, run_id: str, path: Path, before: dict, procs, name: str) -> float:
    t0 = time.monotonic()
    wait_until(lambda: api_healthy(base), 120, 0.25, "the service to be healthy again")
    recovery = time.monotonic() - t0
    wait_until(
        lambda: httpx.get(f"{base}/runs/{run_id}", timeout=10).json()["status"] != "RUNNING", 300, 0.5, "the run to end"
    )
    run = httpx.get(f"{base}/runs/{run_id}", timeout=10).json()
    assert run["status"] == "SUCCEEDED", (run, procs.log(name)[-3000:])
    after = _stored(path)
    assert {k: after[k] for k in before} == before, "a generation stored before the outage changed"
    champ = httpx.get(f"{base}/champions", params={"limit": 50}, timeout=10).json()
    items = champ["data"]
    mine = [c for c in items if c.get("run_id") == run_id]
    assert mine, items
    doc = httpx.get(f"{base}/champions/{mine[0]['id']}/artefact", timeout=10)
    assert doc.status_code == 200, doc.text
    assert np.array_equal(artefact_from(doc.text).genome, _uninterrupted_champion().genome)
    log = procs.log(name)
    assert "Traceback" not in log and "lease lost" not in log, log[-3000:]  # one execution of the run, unbroken
    return recovery


def _submit_and_wait_for_progress(base: str, path: Path) -> tuple[str, dict]:
    r = httpx.post(f"{base}/runs", json=RUN, timeout=30)
    assert r.status_code == 201, r.text
    run_id = r.json()["id"]
    wait_until(
        lambda: httpx.get(f"{base}/runs/{run_id}", timeout=10).json()["generation"] >= 2,
        180,
        0.2,
        "two committed generations",
    )
    return run_id, _stored(path)


@pytest.mark.slow
def test_a_lock_held_past_the_busy_timeout_pauses_the_run_and_it_goes_on(tmp_path):
    path = tmp_path / "busy.db"
    url = f"sqlite:///{path}"
    procs = Processes(tmp_path)
    try:
        base = _serve(procs, url, "serve")
        run_id, before = _submit_and_wait_for_progress(base, path)
        holder = subprocess.Popen([sys.executable, "-c", HOLDER, str(path), "12"], stdout=subprocess.PIPE, text=True)
        try:
            assert holder.stdout.readline().strip() == "locked"
            cause = wait_until(lambda: _degraded(base, "locked"), 10, 0.2, "/health to name the lock")
            assert "database is locked" in cause
            r = httpx.post(f"{base}/runs", json={**RUN, "seed": 6}, timeout=30)
            assert r.status_code == 503 and r.headers.get("retry-after") and "locked" in r.json()["detail"], r.text
            assert httpx.get(f"{base}/runs/{run_id}", timeout=10).json()["status"] == "RUNNING"
        finally:
            holder.wait(timeout=60)
        recovery = _finish_and_compare(base, run_id, path, before, procs, "serve")
        print(f"healthy again {recovery:.2f} s after the lock was released")
        assert recovery < 20, recovery
    finally:
        procs.stop()


def _mount_tmpfs(folder: Path, size: str) -> bool:
    folder.mkdir()
    return (
        subprocess.run(
            ["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(folder)], capture_output=True
        ).returncode
        == 0
    )


@pytest.mark.slow
def test_a_full_disk_pauses_the_run_and_it_resumes_when_space_is_back(tmp_path):
    disk = tmp_path / "disk"
    if not _mount_tmpfs(disk, "24m"):
        pytest.skip("mounting a tmpfs needs root (CI runs as root)")
    procs = Processes(tmp_path)
    try:
        path = disk / "full.db"
        url = f"sqlite:///{path}"
        base = _serve(procs, url, "serve")
        run_id, before = _submit_and_wait_for_progress(base, path)
        filler = disk / "filler"
        subprocess.run(["dd", "if=/dev/zero", f"of={filler}", "bs=64k"], capture_output=True)  # to the last byte
        cause = wait_until(lambda: _degraded(base, "full"), 60, 0.2, "/health to say the disk is full")
        assert "disk is full" in cause
        r = httpx.post(f"{base}/runs", json={**RUN, "seed": 6}, timeout=30)
        assert r.status_code == 503 and r.headers.get("retry-after"), r.text
        assert httpx.get(f"{base}/runs/{run_id}", timeout=10).json()["status"] == "RUNNING"
        time.sleep(3)  # the run waits, it does not fail
        assert httpx.get(f"{base}/runs/{run_id}", timeout=10).json()["status"] == "RUNNING"
        filler.unlink()
        _finish_and_compare(base, run_id, path, before, procs, "serve")
    finally:
        procs.stop()
        subprocess.run(["umount", "-l", str(disk)], capture_output=True)
