"""Acknowledged means durable, whoever else opens the file: a real ``swarmevo serve`` while other processes
open, read and close its database (Python's sqlite3, and ``swarmevo champions import`` on the same URL,
which writes); then runs are submitted, the service is stopped with SIGTERM, and a fresh process must read
every run that was acknowledged. Then the same again with SIGKILL, so that WAL recovery is covered."""

from __future__ import annotations

import signal
import sqlite3
import subprocess
import sys

import httpx
import pytest

from tests.e2e.processes import BIN, ROOT, Processes, api_healthy, environment, free_port, wait_until

RUN = {
    "experiment": "single-b",
    "fitness": "F2",
    "preset": "smoke",
    "overrides": {"generations": 1, "lam": 2, "mu": 1, "steps_full": 50, "heldout": 1},
}
SHIPPED = ROOT / "docs" / "results" / "small" / "champions" / "single-a-F2.json"
READER = """
import sqlite3, sys
conn = sqlite3.connect(sys.argv[1], timeout=30)
print(conn.execute("select count(*) from runs").fetchone()[0], conn.execute("pragma quick_check").fetchone()[0])
conn.close()
"""


def _other_processes_open_the_file(path, url) -> None:
    for _ in range(3):
        out = subprocess.run([sys.executable, "-c", READER, str(path)], capture_output=True, text=True, timeout=60)
        assert out.returncode == 0 and out.stdout.split()[1] == "ok", out.stdout + out.stderr
    imported = subprocess.run(
        [str(BIN / "swarmevo"), "champions", "import", str(SHIPPED), "--database-url", url],
        capture_output=True,
        text=True,
        env=environment(),
        timeout=120,
    )
    assert imported.returncode == 0, imported.stderr
    out = subprocess.run([sys.executable, "-c", READER, str(path)], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr


def _fresh_read(path) -> dict[str, str]:
    """Every run's status, as a new process sees the file (SQLite recovers the WAL if it must)."""
    conn = sqlite3.connect(f"file:{path}?mode=ro", uri=True, timeout=30)
    try:
        assert conn.execute("pragma quick_check").fetchone()[0] == "ok"
        return dict(conn.execute("select id, status from runs").fetchall())
    finally:
        conn.close()


@pytest.mark.slow
@pytest.mark.parametrize("stop", [signal.SIGTERM, signal.SIGKILL], ids=["sigterm", "sigkill"])
def test_every_acknowledged_run_survives_other_processes_and_the_stop(tmp_path, stop):
    path = tmp_path / "service.db"
    url = f"sqlite:///{path}"
    procs = Processes(tmp_path)
    acknowledged: dict[str, str] = {}
    try:
        for round_ in range(2):  # the second start opens the file the first one left
            port = free_port()
            base = f"http://127.0.0.1:{port}/api/v1"
            procs.start(
                f"serve{round_}",
                [str(BIN / "swarmevo"), "serve", "--database-url", url, "--port", str(port), "--workers", "1"],
            )
            wait_until(lambda base=base: api_healthy(base), 90, 0.25, "the service")
            # the api's and the coordinator's engines are open now; others come and go
            _other_processes_open_the_file(path, url)
            for k in range(4):
                r = httpx.post(f"{base}/runs", json={**RUN, "seed": 10 * round_ + k}, timeout=30)
                assert r.status_code == 201, r.text
                acknowledged[r.json()["id"]] = r.json()["status"]
            cancelled = next(iter(acknowledged))
            r = httpx.post(f"{base}/runs/{cancelled}/cancel", json={}, timeout=30)
            assert r.status_code in (200, 202, 409), r.text
            _other_processes_open_the_file(path, url)
            # the coordinator commits its claims and results in between
            wait_until(
                lambda base=base: all(
                    httpx.get(f"{base}/runs/{i}", timeout=10).json()["status"] in ("SUCCEEDED", "CANCELLED", "FAILED")
                    for i in acknowledged
                ),
                180,
                0.5,
                "the runs to end",
            )
            seen = {i: httpx.get(f"{base}/runs/{i}", timeout=10).json()["status"] for i in acknowledged}
            procs.kill(f"serve{round_}", stop)
            stored = _fresh_read(path)
            missing = sorted(set(seen) - set(stored))
            assert not missing, f"acknowledged runs lost after {stop.name}: {missing}"
            assert {i: stored[i] for i in seen} == seen, "a status the api showed was lost"
            assert set(seen.values()) <= {"SUCCEEDED", "CANCELLED"}, seen
    finally:
        procs.stop()
