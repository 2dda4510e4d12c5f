"""Processes that start at once on an empty database all come up on it: one creates the schema, the others
wait for it and find it done. Before, the second of two api replicas (test_failover's) could see the tables
without their revision and refuse the database, and on SQLite two creators collided ('table alembic_version
already exists'). A race: each database is opened by several processes at once, over several databases."""

from __future__ import annotations

import subprocess
import sys

import pytest

from storage.door import open_repository, schema_revision
from storage.engine import head_revision

OPEN = "import sys; from storage.door import open_repository as o; o(sys.argv[1], check=False).engine.dispose()"
PROCESSES = 5
DATABASES = 3


@pytest.mark.slow
@pytest.mark.parametrize("backend", ["sqlite", pytest.param("postgres", marks=pytest.mark.postgres)])
def test_processes_starting_at_once_on_an_empty_database_all_open_it(backend, tmp_path, request):
    if backend == "postgres":
        urls = [request.getfixturevalue("postgres")() for _ in range(DATABASES)]
    else:
        urls = [f"sqlite:///{tmp_path / f'fresh-{i}.db'}" for i in range(DATABASES)]
    failures = []
    for url in urls:
        procs = [
            subprocess.Popen([sys.executable, "-c", OPEN, url], stderr=subprocess.PIPE, text=True)
            for _ in range(PROCESSES)
        ]
        try:
            for proc in procs:
                _, err = proc.communicate(timeout=180)
                if proc.returncode:
                    failures.append((err.strip().splitlines() or [f"exit {proc.returncode}"])[-1])
        finally:
            for proc in procs:
                proc.kill()
                proc.wait()
        repo = open_repository(url, check=False, create_if_empty=False)
        try:
            assert schema_revision(repo) == head_revision()
        finally:
            repo.engine.dispose()
    assert not failures, failures
