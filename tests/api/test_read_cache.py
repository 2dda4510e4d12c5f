"""The read routes' cache (api/read_cache.py) on SQLite and PostgreSQL: an unchanged database is answered
from the cache, and anything committed by another process's connection is in the very next answer."""

import time

import pytest
from fastapi.testclient import TestClient

from api.app import create_app
from services.settings import Settings
from tests.api.conftest import LOOPBACK
from tests.helpers import sqlite_repository

SPEC = {"experiment": "composite", "fitness": "F2", "preset": "smoke", "seed": 1, "overrides": {}}


@pytest.mark.parametrize("backend", ["sqlite", pytest.param("postgres", marks=pytest.mark.postgres)])
def test_answers_are_kept_until_anything_is_committed_and_never_after(backend, tmp_path, request):
    url = request.getfixturevalue("postgres")() if backend == "postgres" else f"sqlite:///{tmp_path / 'c.db'}"
    served, other = sqlite_repository(url), sqlite_repository(url)  # the api's engine, and another process's
    app = create_app(Settings(database_url=url), served)
    cache = app.state.read_cache
    try:
        with TestClient(app, base_url=LOOPBACK) as client:
            assert client.get("/api/v1/runs").json() == {"data": [], "count": 0}
            misses = cache.misses
            for _ in range(3):
                assert client.get("/api/v1/runs").json()["count"] == 0
            assert cache.misses == misses and cache.hits >= 3  # nothing committed: no query was made

            run = other.create_run("from elsewhere", SPEC, 8, 1000)
            listed = client.get("/api/v1/runs").json()
            assert [r["id"] for r in listed["data"]] == [run.id]  # the next answer has it
            assert client.get(f"/api/v1/runs/{run.id}").json()["status"] == "QUEUED"
            other.claim_run("elsewhere", 30)
            assert client.get(f"/api/v1/runs/{run.id}").json()["status"] == "RUNNING"
            ages = []
            for _ in range(2):  # kept records, but the answer is of its own time
                time.sleep(0.05)
                ages.append(client.get(f"/api/v1/runs/{run.id}").json()["heartbeat_age_seconds"])
            assert ages[1] >= ages[0] + 0.04, ages
            assert client.get("/api/v1/runs", params={"status": "QUEUED"}).json()["count"] == 0

            # a miss of another key, and a 404, are not kept in place of the answer
            assert client.get("/api/v1/runs/nope").status_code == 404
            assert client.get("/api/v1/champions").json() == {"data": [], "count": 0}
            assert client.get("/api/v1/health").json()["database"] == (
                "postgresql" if backend == "postgres" else "sqlite"
            )
    finally:
        served.engine.dispose()
        other.engine.dispose()
