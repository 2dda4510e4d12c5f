"""``bench storage`` and ``bench api`` as a user runs them, on SQLite and PostgreSQL side by side: every figure
there and sane (no timing is asserted: the numbers are the benchmark's to report, not a test's)."""

import json

import pytest

from tests.helpers import swarmevo


@pytest.mark.postgres
def test_bench_storage_writes_generations_on_both_backends_side_by_side(tmp_path, postgres):
    pg = postgres()
    done = swarmevo(
        "bench",
        "storage",
        "--json",
        "--generations",
        "2",
        "--lam",
        "20",
        "--database-url",
        str(tmp_path / "s.db"),
        "--database-url",
        pg,
    )
    assert done.returncode == 0, done.stderr
    report = json.loads(done.stdout)
    assert [d["backend"] for d in report["databases"]] == ["sqlite", "postgresql"]
    assert report["state_bytes"] > 60 * 883 * 8  # the paper's single arm's μ parents, at least
    for d in report["databases"]:
        assert set(d["ms"]) == {
            "save_candidates",
            "record_results",
            "commit_generation",
            "generation",
            "list_runs",
            "get_run",
            "generation_metrics",
            "champions",
        }
        assert all(v > 0 for v in d["ms"].values())
    assert all(v == 1.0 for v in report["databases"][0]["ratio"].values())

    again = swarmevo("bench", "storage", "--database-url", pg)  # it wrote a run there: not empty any more
    assert again.returncode == 2 and "is not empty" in again.stderr


@pytest.mark.postgres
def test_bench_api_drives_a_real_server_on_each_backend(tmp_path, postgres):
    pg = postgres()
    done = swarmevo(
        "bench",
        "api",
        "--json",
        "--seconds",
        "0.4",
        "--rounds",
        "1",
        "--connections",
        "4",
        "--database-url",
        str(tmp_path / "a.db"),
        "--database-url",
        pg,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    report = json.loads(done.stdout)
    assert [d["backend"] for d in report["databases"]] == ["sqlite", "postgresql"]
    for d in report["databases"]:
        assert [r["route"] for r in d["routes"]] == [
            "/api/v1/health",
            "/api/v1/names",
            "/api/v1/runs",
            "/api/v1/champions",
        ]
        for r in d["routes"]:
            assert r["errors"] == 0 and r["requests"] > 0 and r["per_second"] > 0, r
            assert 0 < r["p50_ms"] <= r["p99_ms"], r


def test_bench_api_reports_a_route_that_fails_as_errors(tmp_path):
    done = swarmevo(
        "bench",
        "api",
        "--json",
        "--seconds",
        "0.3",
        "--rounds",
        "1",
        "--connections",
        "2",
        "--route",
        "/api/v1/runs/nope",
        "--database-url",
        str(tmp_path / "b.db"),
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    (route,) = json.loads(done.stdout)["databases"][0]["routes"]
    assert route["errors"] == route["requests"] > 0  # every answer a 404, and counted as such
