import csv
import io
import json

import pytest
from fastapi.testclient import TestClient

from api.app import create_app
from services.run.coordinator import Coordinator
from services.run.evaluators import LocalEvaluator
from services.run.experiment import ExperimentSpec
from services.run.submit import submit
from services.settings import Settings
from tests.api.conftest import LOOPBACK
from tests.helpers import sqlite_repository
from worker.controllers import artefact as art

V1 = "/api/v1"


def test_health_and_openapi(client, finished):
    health = client.get(f"{V1}/health").json()
    assert health["status"] == "ok" and health["database"] == "sqlite"
    url = finished[0]
    assert url.split("///", 1)[1] not in client.get(f"{V1}/health").text  # no path in a public reply
    spec = client.get(f"{V1}/openapi.json").json()
    assert f"{V1}/runs" in spec["paths"] and f"{V1}/champions/{{champion_id}}/artefact" in spec["paths"]


def test_create_list_get_and_cancel_a_run(client):
    r = client.post(
        f"{V1}/runs",
        json={
            "experiment": "single-b",
            "fitness": "F1",
            "preset": "smoke",
            "seed": 4,
            "name": "mine",
            "overrides": {"lam": 6},
        },
    )
    assert r.status_code == 201
    run = r.json()
    assert run["status"] == "QUEUED" and run["overrides"] == {"lam": 6} and run["generations_total"] == 2
    listed = client.get(f"{V1}/runs", params={"experiment": "single-b"}).json()
    assert listed["count"] >= 1 and any(x["id"] == run["id"] for x in listed["data"])
    assert client.get(f"{V1}/runs/{run['id']}").json()["name"] == "mine"
    cancelled = client.post(f"{V1}/runs/{run['id']}/cancel", json={}).json()
    assert cancelled["status"] == "CANCELLED"


def test_finished_run_reports_progress_and_generations(client, finished):
    _, _, run_id = finished
    run = client.get(f"{V1}/runs/{run_id}").json()
    assert run["status"] == "SUCCEEDED" and run["generation"] == run["generations_total"] == 8
    assert run["world_steps_done"] == run["world_steps_total"] and run["eta_seconds"] == 0
    gens = client.get(f"{V1}/runs/{run_id}/generations").json()
    assert gens["count"] == 8 and [g["seq"] for g in gens["data"]] == list(range(8))
    later = client.get(f"{V1}/runs/{run_id}/generations", params={"after": 5}).json()
    assert [g["seq"] for g in later["data"]] == [6, 7]

    table = client.get(f"{V1}/runs/{run_id}/generations.csv")  # the same rows, for pandas
    assert table.status_code == 200 and table.headers["content-type"].startswith("text/csv")
    assert f'filename="run-{run_id}-generations.csv"' in table.headers["content-disposition"]
    rows = list(csv.DictReader(io.StringIO(table.text)))
    assert [int(r["seq"]) for r in rows] == list(range(8))
    assert [float(r["best"]) for r in rows] == [g["best"] for g in gens["data"]]
    assert rows[0].keys() == gens["data"][0].keys()
    assert client.get(f"{V1}/runs/nope/generations.csv").status_code == 404


def test_sse_stream_resumes_from_last_event_id(client, finished):
    _, _, run_id = finished
    with client.stream("GET", f"{V1}/runs/{run_id}/events", headers={"Last-Event-ID": "4"}) as r:
        assert r.headers["content-type"].startswith("text/event-stream")
        text = "".join(r.iter_text())
    ids = [int(line[4:]) for line in text.splitlines() if line.startswith("id: ")]
    assert ids == [5, 6, 7]
    assert "event: status" in text and text.rstrip().endswith('"status": "SUCCEEDED"}')


def test_champions_query_artefact_etag_and_replay(client, finished):
    _, _, run_id = finished
    rows = client.get(f"{V1}/champions", params={"experiment": "composite", "fitness": "F2"}).json()
    assert rows["count"] >= 4
    fitness = [c["heldout_fitness"] for c in rows["data"]]
    assert fitness == sorted(fitness, reverse=True)
    mine = client.get(f"{V1}/champions", params={"run_id": run_id}).json()
    assert mine["count"] >= 4 and {c["run_id"] for c in mine["data"]} == {run_id}
    assert client.get(f"{V1}/champions", params={"run_id": "no-such-run"}).json() == {"data": [], "count": 0}
    top = client.get(f"{V1}/champions", params={"task": "allocation"}).json()["data"][0]
    episodes = top["heldout"]["episodes"]  # every held-out episode's metrics, beside their means
    assert [e["seed"] for e in episodes] == top["heldout"]["seeds"]
    assert sum(e["resources_collected"] for e in episodes) / len(episodes) == pytest.approx(
        top["heldout"]["resources_collected"]
    )
    r = client.get(top["artefact_url"])
    assert r.status_code == 200 and r.headers["etag"]
    doc = art.loads(r.text)
    assert doc.kind == "composite" and doc.provenance["run_id"] == run_id
    assert client.get(top["artefact_url"], headers={"If-None-Match": r.headers["etag"]}).status_code == 304
    replay = client.post(f"{V1}/champions/{top['id']}/replays", json={"seed": 11, "steps": 120, "every": 40}).json()
    assert replay["steps"] == 120 and len(replay["trajectory"]["frames"]) == 4
    assert set(replay["metrics"]) >= {"resources_collected", "packages_unpacked"}
    sub = client.get(f"{V1}/champions", params={"task": "transportation"}).json()["data"][0]
    assert client.post(f"{V1}/champions/{sub['id']}/replays", json={"seed": 1, "steps": 50}).status_code == 200


def test_a_replay_downloads_as_an_mp4_video(client, tmp_path):
    import imageio.v3 as iio

    top = client.get(f"{V1}/champions", params={"task": "allocation"}).json()["data"][0]
    r = client.post(f"{V1}/champions/{top['id']}/videos", json={"seed": 11, "steps": 120, "every": 40})
    assert r.status_code == 200 and r.headers["content-type"] == "video/mp4"
    assert r.headers["content-disposition"].endswith(f'champion-{top["id"]}-seed-11.mp4"')
    (tmp_path / "v.mp4").write_bytes(r.content)
    assert iio.imread(tmp_path / "v.mp4", index=None, plugin="FFMPEG").shape[0] == 4  # as the replay's frames
    assert client.post(f"{V1}/champions/{top['id']}/videos", json={"seed": 1, "steps": 99999}).status_code == 422


@pytest.mark.parametrize(
    "body, field",
    [
        ({"experiment": "flying", "fitness": "F1"}, "experiment"),
        ({"experiment": "composite", "fitness": "F3"}, "fitness"),
        ({"experiment": "composite", "fitness": "F1", "seed": -1}, "seed"),
        ({"experiment": "composite", "fitness": "F1", "overrides": {"generations": 100000}}, "generations"),
        ({"experiment": "composite", "fitness": "F1", "overrides": {"lam": 5000}}, "lam"),
        ({"experiment": "composite", "fitness": "F1", "overrides": {"episodes": 99}}, "episodes"),
        ({"experiment": "composite", "fitness": "F1", "overrides": {"steps_full": 10**6}}, "steps_full"),
        ({"experiment": "composite", "fitness": "F1", "overrides": {"mu": 9}}, "lam"),
        ({"experiment": "composite", "fitness": "F1", "overrides": {"lamda": 9}}, "lamda"),
        ({"experiment": "composite", "fitness": "F1", "colour": "red"}, "colour"),
        ({"experiment": "composite", "fitness": "F1", "overrides": {"collision_weight": -0.5}}, "collision_weight"),
        ({"experiment": "composite", "fitness": "F1", "overrides": {"collision_weight": "0.1"}}, "collision_weight"),
        ({"experiment": "composite", "fitness": "F1", "overrides": {"strategy": "nelder-mead"}}, "strategy"),
    ],
)
def test_bad_bodies_get_422_naming_the_field(client, body, field):
    r = client.post(f"{V1}/runs", json=body)
    assert r.status_code == 422
    assert field in json.dumps(r.json()["detail"])


def test_collision_weight_reaches_the_exploration_stage_only(client):
    body = {"experiment": "composite", "fitness": "F2", "overrides": {"collision_weight": 0.25}}
    run = client.post(f"{V1}/runs", json=body).json()
    assert run["overrides"] == {"collision_weight": 0.25}


def test_the_strategy_is_chosen_in_the_body_and_kept_with_the_run(client):
    body = {"experiment": "single-a", "fitness": "F2", "overrides": {"strategy": "cma"}}
    run = client.post(f"{V1}/runs", json=body).json()
    assert run["overrides"] == {"strategy": "cma"}
    spec = client.get(f"{V1}/openapi.json").json()["components"]["schemas"]["Overrides"]["properties"]["strategy"]
    assert "cma" in json.dumps(spec) and "mu-lambda" in json.dumps(spec)


def test_the_portable_controller_is_served_beside_the_artefacts(client):
    from worker import portable_controller

    r = client.get(f"{V1}/champions/controller.py")
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/x-python")
    assert r.text == open(portable_controller.__file__).read()
    assert f"{V1}/champions/controller.py" in client.get(f"{V1}/openapi.json").json()["paths"]


def test_bad_ids_and_params_are_4xx(client):
    assert client.get(f"{V1}/runs/does-not-exist").status_code == 404
    assert client.post(f"{V1}/runs/does-not-exist/cancel", json={}).status_code == 404
    assert client.get(f"{V1}/champions/999999").status_code == 404
    assert client.get(f"{V1}/champions/abc").status_code == 422
    assert client.get(f"{V1}/champions/0").status_code == 422
    assert client.get(f"{V1}/runs", params={"limit": 0}).status_code == 422
    assert client.get(f"{V1}/runs", params={"status": "DANCING"}).status_code == 422
    misspelt = client.get(f"{V1}/champions", params={"experimant": "composite"})  # not ignored: refused
    assert misspelt.status_code == 422 and misspelt.json()["detail"][0]["loc"] == ["query", "experimant"]
    assert "this route takes: experiment, fitness, limit, offset, run_id, task" in misspelt.text
    assert client.get(f"{V1}/names", params={"x": 1}).status_code == 422
    assert (
        client.post(f"{V1}/runs", content=b"{not json", headers={"content-type": "application/json"}).status_code == 422
    )


def test_mutating_routes_need_the_token_when_configured(token_client):
    body = {"experiment": "composite", "fitness": "F1"}
    assert token_client.post(f"{V1}/runs", json=body).status_code == 401
    assert token_client.post(f"{V1}/runs", json=body, headers={"Authorization": "Bearer wrong"}).status_code == 401
    ok = token_client.post(f"{V1}/runs", json=body, headers={"Authorization": "Bearer s3cret"})
    assert ok.status_code == 201
    assert token_client.get(f"{V1}/runs").status_code == 200  # reading needs no token
    assert token_client.post(f"{V1}/runs/{ok.json()['id']}/cancel", json={}).status_code == 401


def test_metrics_are_prometheus_text(client):
    text = client.get(f"{V1}/metrics").text
    assert 'swarmevo_runs{status="SUCCEEDED"}' in text and "swarmevo_queue_depth" in text


def test_a_body_that_is_not_utf8_is_a_400(client):
    r = client.post(f"{V1}/runs", content=b"\x9a,S", headers={"content-type": "application/json"})
    assert r.status_code == 400


def test_huge_offsets_are_refused_not_crashed_on(client):
    # found by schemathesis: SQLite cannot bind integers of 2**63 and more
    assert client.get(f"{V1}/runs", params={"offset": 2**63}).status_code == 422
    assert client.get(f"{V1}/champions", params={"offset": 2**63}).status_code == 422
    assert client.get(f"{V1}/runs/x/generations", params={"after": 2**63}).status_code == 422


class _BrokenRepository:
    """A repository with a bug: what a server bug looks like to the routes."""

    def __init__(self, repo):
        self._repo = repo

    def __getattr__(self, name):
        return getattr(self._repo, name)

    def list_runs(self, **_kwargs):
        raise ValueError("a bug, not the client's fault")


def test_a_server_bug_is_a_logged_500_not_a_client_error(finished, caplog):
    url, repo, run_id = finished
    app = create_app(Settings(database_url=url), _BrokenRepository(repo))
    with TestClient(app, base_url=LOOPBACK, raise_server_exceptions=False) as c:
        r = c.get(f"{V1}/runs")
        assert c.get(f"{V1}/runs/{run_id}").status_code == 200  # the rest still works
    assert r.status_code == 500 and "bug" not in r.text and "log" in r.json()["detail"]
    assert any("GET /api/v1/runs failed" in m.getMessage() for m in caplog.records)


def test_a_run_names_the_stages_it_took_from_the_stage_cache(tmp_path):
    url = f"sqlite:///{tmp_path / 'cache.db'}"
    repo = sqlite_repository(url)
    spec = {"steps_subtask": 40, "steps_full": 40}
    first = submit(repo, ExperimentSpec.make("composite", "F1", "smoke", 5, spec), "first")
    second = submit(repo, ExperimentSpec.make("composite", "F2", "smoke", 5, spec), "second")
    coordinator = Coordinator(repo, LocalEvaluator(), lease_seconds=10, max_runs=1, poll_seconds=0.05)
    coordinator.serve(exit_when_idle=True)
    coordinator.join()
    with TestClient(create_app(Settings(database_url=url), repo), base_url=LOOPBACK) as c:
        assert c.get(f"/api/v1/runs/{first.id}").json()["cached_stages"] == {}
        body = c.get(f"/api/v1/runs/{second.id}").json()
        assert body["cached_stages"] == {s: first.id for s in ("exploration", "decomposition", "transportation")}
        assert body["world_steps_done"] == body["world_steps_total"] < first.world_steps_total
        assert c.get("/api/v1/runs").json()["data"][0]["cached_stages"] is None  # listed without the lookup


def test_the_experiment_schema_is_served(client):
    from services.run.documents.schema import experiment_schema

    r = client.get(f"{V1}/schemas/experiment")
    assert r.status_code == 200 and r.headers["content-type"].startswith("application/schema+json")
    assert r.json() == experiment_schema()


def _paper_document(**changes):
    from services.run.documents.compile import paper_document

    return {**paper_document("single-a", "F2", preset="smoke", seed=11), **changes}


def test_a_run_is_submitted_as_a_document_stored_verbatim_and_evolved(tmp_path):
    url = f"sqlite:///{tmp_path / 'docs.db'}"
    repo = sqlite_repository(url)
    document = _paper_document(name="my-single-a")
    with TestClient(create_app(Settings(database_url=url), repo), base_url=LOOPBACK) as c:
        wrapped = c.post(f"{V1}/runs", json={"document": document, "overrides": {"steps_full": 40}})
        assert wrapped.status_code == 201, wrapped.text
        bare = c.post(f"{V1}/runs", json=document)  # the document itself as the body
        assert bare.status_code == 201 and bare.json()["seed"] == 11 and bare.json()["preset"] == "smoke"
        run = wrapped.json()
        assert (run["experiment"], run["fitness"], run["name"]) == ("single-a", "F2", "my-single-a-smoke-seed11")
        coordinator = Coordinator(repo, LocalEvaluator(), lease_seconds=10, max_runs=1, poll_seconds=0.05)
        repo.request_cancel(bare.json()["id"])  # only the first is run here
        coordinator.serve(exit_when_idle=True)
        coordinator.join()
        got = c.get(f"{V1}/runs/{run['id']}").json()
        assert got["status"] == "SUCCEEDED" and got["document"] == document and len(got["document_sha256"]) == 64
        assert c.get(f"{V1}/runs").json()["data"][0]["document"] is None  # a list stays light
        champion = c.get(f"{V1}/champions").json()["data"][0]
        artefact = c.get(f"{V1}/champions/{champion['id']}/artefact").json()
        assert artefact["provenance"]["experiment"]["document_sha256"] == got["document_sha256"]


@pytest.mark.parametrize(
    "body, loc, msg",
    [
        (
            {"document": _paper_document(tree={**_paper_document()["tree"], "fitness": "F_xy"})},
            ["body", "document", "tree", "fitness"],
            "unknown term 'F_xy'",
        ),
        (
            {"document": _paper_document(world={"n_packages": 300})},
            ["body", "document", "world", "n_packages"],
            "cannot be placed",
        ),
        (
            {"document": _paper_document(), "overrides": {"lam": 1, "mu": 2}},
            ["body", "document", "tree", "evolution", "lam"],
            "must be at least mu",
        ),
        ({"document": _paper_document(), "experiment": "single-a"}, ["body"], "not both"),
        ({"preset": "smoke"}, ["body"], "give experiment and fitness"),
    ],
)
def test_a_bad_document_is_a_422_naming_its_path_and_nothing_is_stored(client, body, loc, msg):
    before = client.get(f"{V1}/runs").json()["count"]
    r = client.post(f"{V1}/runs", json=body)
    assert r.status_code == 422, r.text
    detail = r.json()["detail"][0]
    assert detail["loc"][: len(loc)] == loc and msg in detail["msg"], detail
    assert client.get(f"{V1}/runs").json()["count"] == before
