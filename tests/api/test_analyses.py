"""/api/v1/analyses: stored champions over a grid, submitted, bounded, run by the coordinator, followed over
SSE, and shown with its plots."""

from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from api.app import create_app
from services.run.coordinator import Coordinator
from services.run.evaluators import LocalEvaluator
from services.run.references import import_champions
from services.settings import Settings
from tests.helpers import sqlite_repository

V1 = "/api/v1"
LOOPBACK = "http://127.0.0.1"
SHIPPED = Path(__file__).resolve().parents[2] / "docs" / "results" / "small" / "champions"


@pytest.fixture
def service(tmp_path):
    url = f"sqlite:///{tmp_path / 'an.db'}"
    repo = sqlite_repository(url)
    imported = import_champions(repo, [SHIPPED / "composite-F2.json", SHIPPED / "single-b-F2.json"])
    ids = [i.champion.id for i in imported]
    with TestClient(
        create_app(Settings(database_url=url, max_run_world_steps=10**6), repo), base_url=LOOPBACK
    ) as client:
        yield client, repo, ids


GRID = {"robots": [10, 30], "failures": [0, 3], "sensor_noise": [0.0, 0.2]}


def test_an_analysis_is_submitted_run_followed_and_plotted(service):
    client, repo, ids = service
    r = client.post(f"{V1}/analyses", json={"champions": ids, "grid": GRID, "layouts": 2, "steps": 50})
    assert r.status_code == 201, r.text
    a = r.json()
    assert a["status"] == "QUEUED" and a["cells_total"] == 16 and a["world_steps_total"] == 16 * 2 * 50
    assert [c["label"] for c in a["spec"]["champions"]] == [f"composite-F2-{ids[0]}", f"single-b-F2-{ids[1]}"]
    assert client.get(f"{V1}/analyses").json()["count"] == 1
    coordinator = Coordinator(repo, LocalEvaluator(), lease_seconds=10)
    coordinator.serve(exit_when_idle=True)
    coordinator.join()
    done = client.get(f"{V1}/analyses/{a['id']}").json()
    assert done["status"] == "SUCCEEDED" and done["cells_done"] == 16
    rows = done["summary"]["rows"]
    assert len(rows) == 16 and rows[0]["own"] and rows[0]["champion"] == f"composite-F2-{ids[0]}"
    assert sorted(Path(p).name for p in done["plots"]) == ["failures.png", "robots.png", "sensor_noise.png"]
    png = client.get(done["plots"][0])
    assert png.status_code == 200 and png.headers["content-type"] == "image/png" and png.content[:4] == b"\x89PNG"
    assert client.get(f"{V1}/analyses/{a['id']}/plots/objects.png").status_code == 404
    with client.stream("GET", f"{V1}/analyses/{a['id']}/events") as stream:
        text = "".join(stream.iter_text())
    assert text.count("event: cell") == 16 and "event: end" in text and '"SUCCEEDED"' in text
    with client.stream("GET", f"{V1}/analyses/{a['id']}/events", headers={"Last-Event-ID": "14"}) as stream:
        assert "".join(stream.iter_text()).count("event: cell") == 1  # resumes after seq 14


@pytest.mark.parametrize(
    "body, loc, message",
    [
        ({"champions": [999], "grid": GRID}, ["body", "champions", "0"], "champion 999 not found"),
        ({"champions": [1], "grid": {"robots": [10], "failures": [20]}}, ["body", "grid"], "20 robots cannot fail"),
        (
            {"champions": [1], "grid": {"sensor_noise": [-1.0]}},
            ["body", "grid", "sensor_noise"],
            "greater than or equal to 0",
        ),
        ({"champions": [1], "grid": {"robots": [10, 10]}}, ["body", "grid", "robots"], "names a value twice"),
        ({"champions": [1], "grid": {"arena": "huge"}}, ["body", "grid", "arena"], "Input should be"),
        ({"champions": [1, 1]}, ["body", "champions"], "names a champion twice"),
        ({"champions": [1], "layouts": 0}, ["body", "layouts"], "greater than or equal to 1"),
        ({"champions": [1], "grid": {"robots": [10]}, "extra": 1}, ["body", "extra"], "Extra inputs"),
        ({"champions": [1], "layouts": 1000, "steps": 100000}, ["body"], "SWARMEVO_MAX_RUN_WORLD_STEPS"),
    ],
)
def test_a_bad_analysis_is_refused_naming_the_field_and_nothing_is_stored(service, body, loc, message):
    client, repo, ids = service
    body = {**body, "champions": [ids[0] if c == 1 else c for c in body["champions"]]}
    r = client.post(f"{V1}/analyses", json=body)
    assert r.status_code == 422, r.text
    detail = r.json()["detail"][0]
    assert [str(x) for x in detail["loc"]][: len(loc)] == loc and message in detail["msg"], detail
    assert repo.list_analyses()[1] == 0


def test_a_queued_analysis_is_cancelled_and_an_unknown_one_is_404(service):
    client, _, ids = service
    a = client.post(f"{V1}/analyses", json={"champions": ids[:1], "layouts": 1, "steps": 10}).json()
    assert client.post(f"{V1}/analyses/{a['id']}/cancel", json={}).json()["status"] == "CANCELLED"
    assert client.get(f"{V1}/analyses/nope").status_code == 404
