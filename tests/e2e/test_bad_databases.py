"""Every bad database gives the service one line and exit code 2 at start, and nothing on disk changes."""

from __future__ import annotations

import sqlite3
import subprocess
import time

import httpx
import pytest

from tests.e2e.processes import BIN, Processes, api_healthy, environment, free_port, wait_until


def _start(url: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [str(BIN / "swarmevo"), "api", "--database-url", url, "--port", str(free_port())],
        capture_output=True,
        text=True,
        timeout=90,
        env=environment(),
    )


def _made(tmp_path, kind: str):
    p = tmp_path / "db.sqlite"
    if kind == "random bytes":
        p.write_bytes(bytes(range(256)) * 64)
    elif kind == "not sqlite":
        p.write_text("this is a text file, not a database\n")
    elif kind == "directory":
        p.mkdir()
    elif kind == "corrupted":
        conn = sqlite3.connect(p)
        conn.execute("CREATE TABLE t (x)")
        conn.executemany("INSERT INTO t VALUES (?)", [(str(i) * 50,) for i in range(2000)])
        conn.commit()
        conn.close()
        raw = bytearray(p.read_bytes())
        raw[4096:12288] = b"\xff" * 8192  # pages 2 and 3 overwritten, the header left intact
        p.write_bytes(bytes(raw))
    return p


@pytest.mark.parametrize(
    "kind, needle",
    [
        ("random bytes", "not a SQLite database"),
        ("not sqlite", "not a SQLite database"),
        ("directory", "is a directory"),
        ("corrupted", "corrupted"),
    ],
)
def test_a_bad_database_file_is_one_line_and_exit_2(tmp_path, kind, needle):
    p = _made(tmp_path, kind)
    before = p.read_bytes() if p.is_file() else None
    out = _start(f"sqlite:///{p}")
    assert out.returncode == 2, out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], out.stderr
    assert (p.read_bytes() if p.is_file() else None) == before  # left as it was


def test_memory_and_a_locked_database_are_refused(tmp_path):
    out = _start("sqlite:///:memory:")
    assert out.returncode == 2 and "in-memory" in out.stderr and len(out.stderr.strip().splitlines()) == 1
    p = tmp_path / "locked.db"
    holder = sqlite3.connect(p, isolation_level=None)
    holder.execute("CREATE TABLE t (x)")
    holder.execute("BEGIN EXCLUSIVE")
    try:
        out = _start(f"sqlite:///{p}")
    finally:
        holder.close()
    assert out.returncode == 2 and "locked by another process" in out.stderr, out.stderr
    assert len(out.stderr.strip().splitlines()) == 1


def test_a_database_locked_while_the_api_runs_gets_503_then_recovers(tmp_path):
    """Another process holds the write lock while the api serves: reads go on (WAL readers never wait),
    writes are answered 503 with the cause and a Retry-After once the api's busy timeout is over, never a
    bare 500; once the lock is gone the same requests work and nothing stored was lost."""
    p = tmp_path / "shared.db"
    url = f"sqlite:///{p}"
    port = free_port()
    base = f"http://127.0.0.1:{port}/api/v1"
    procs = Processes(tmp_path)
    try:
        procs.start("api", [str(BIN / "swarmevo"), "api", "--database-url", url, "--port", str(port)])
        wait_until(lambda: api_healthy(base), 60, 0.3, "the api")
        body = {"experiment": "single-a", "fitness": "F2", "preset": "smoke", "seed": 1}
        first = httpx.post(f"{base}/runs", json=body)
        assert first.status_code == 201, first.text
        run_id = first.json()["id"]
        holder = sqlite3.connect(p, isolation_level=None)
        holder.execute("BEGIN IMMEDIATE")  # the write lock, held as a stuck process would hold it
        holder.execute("UPDATE runs SET name = 'held'")
        try:
            assert httpx.get(f"{base}/runs/{run_id}").json()["name"] != "held"  # reads see the last commit
            for path, kwargs in (("/runs", {"json": body}), (f"/runs/{run_id}/cancel", {"json": {}})):
                t0 = time.monotonic()
                r = httpx.post(f"{base}{path}", timeout=30, **kwargs)
                assert r.status_code == 503, (path, r.status_code, r.text)
                assert "database is locked" in r.json()["detail"] and r.headers["Retry-After"] == "5"
                assert time.monotonic() - t0 < 15
        finally:
            holder.execute("ROLLBACK")
            holder.close()
        runs = httpx.get(f"{base}/runs").json()
        assert [r["id"] for r in runs["data"]] == [run_id]
        assert not httpx.get(f"{base}/runs/{run_id}").json()["cancel_requested"]
        assert httpx.post(f"{base}/runs", json=body).status_code == 201
    finally:
        procs.stop()
    assert "Traceback" not in procs.log("api")
