"""Helpers shared by the test suite (the processes of end-to-end tests are in tests/e2e/processes.py)."""

from __future__ import annotations

import os
import subprocess
import sys
from datetime import datetime, timedelta
from pathlib import Path

from storage.engine import ensure_schema, make_engine
from storage.records import LeaseLost
from storage.repository import SqlRepository, utcnow

ROOT = Path(__file__).resolve().parents[1]


def sqlite_repository(url: str, clock=None) -> SqlRepository:
    """A repository on the SQLite database at ``url``, its schema created if the file is new."""
    engine = make_engine(url)
    ensure_schema(engine, url)
    return SqlRepository(engine) if clock is None else SqlRepository(engine, clock)


class Clock:
    """Now, advanced by the test instead of by sleeping: a lease expires exactly when the test says."""

    def __init__(self) -> None:
        self.now = utcnow()

    def __call__(self) -> datetime:
        return self.now

    def advance(self, seconds: float) -> None:
        self.now += timedelta(seconds=seconds)


class CrashAfter:
    """The repository of a process that dies after ``n`` writes of its own through ``method``: committed
    generations (a coordinator), by default, or recorded cells (an analysis)."""

    def __init__(self, repo, n: int, method: str = "commit_generation") -> None:
        self._repo, self._left, self._method = repo, n, method

    def __getattr__(self, name):
        attr = getattr(self._repo, name)
        if name != self._method:
            return attr

        def write(*args, **kwargs):
            if self._left == 0:
                raise LeaseLost("the process died here")
            self._left -= 1
            return attr(*args, **kwargs)

        return write


def swarmevo(*args: str, timeout: int = 300) -> subprocess.CompletedProcess:
    """The ``swarmevo`` command in a subprocess, as a user runs it."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run(
        [sys.executable, "-m", "api.cli", *args], capture_output=True, text=True, timeout=timeout, env=env, cwd=ROOT
    )
