"""Every bad database gives the service one line and exit code 2 at start, and nothing on disk changes."""

from __future__ import annotations

import sqlite3
import subprocess

import pytest

from tests.e2e.processes import BIN, environment, free_port


def _start(url: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(BIN / "swarmevo"), "api", "--database-url", url, "--port", str(free_port())],
                          capture_output=True, text=True, timeout=90, env=environment())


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


@pytest.mark.parametrize("kind, needle", [("random bytes", "not a SQLite database"),
                                          ("not sqlite", "not a SQLite database"),
                                          ("directory", "is a directory"),
                                          ("corrupted", "corrupted")])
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
