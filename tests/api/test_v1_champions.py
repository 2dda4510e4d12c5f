"""A database left by SPEC v1: its champions still download, but a replay says why it cannot run under v2."""

import json

import sqlalchemy as sa
from fastapi.testclient import TestClient

from api.app import create_app
from services.run.coordinator import Coordinator
from services.run.evaluators import LocalEvaluator
from services.run.experiment import ExperimentSpec
from services.run.submit import submit
from services.settings import Settings
from tests.helpers import sqlite_repository

V1 = "/api/v1"


def _strip_sensors(doc: dict) -> dict:
    doc = {k: v for k, v in doc.items() if k != "sensors"}
    if "children" in doc:
        doc["children"] = [_strip_sensors(c) for c in doc["children"]]
    return doc


def test_a_v1_champion_downloads_as_stored_and_its_replay_is_refused_with_the_reason(tmp_path):
    url = f"sqlite:///{tmp_path / 'v1.db'}"
    repo = sqlite_repository(url)
    submit(repo, ExperimentSpec.make("single-b", "F2", "smoke", 2), "old")
    coordinator = Coordinator(repo, LocalEvaluator(), lease_seconds=10)
    coordinator.serve(exit_when_idle=True)
    coordinator.join()
    with repo.engine.begin() as conn:  # what a v1 coordinator stored: the same document without the field
        for sha, document in conn.execute(sa.text("SELECT sha256, document FROM artefacts")).all():
            v1 = json.dumps(_strip_sensors(json.loads(document)))
            conn.execute(sa.text("UPDATE artefacts SET document = :d WHERE sha256 = :s"), {"d": v1, "s": sha})
    with TestClient(create_app(Settings(database_url=url), repo), base_url="http://127.0.0.1") as client:
        champion = client.get(f"{V1}/champions", params={"task": "single-b"}).json()["data"][0]
        download = client.get(champion["artefact_url"])
        assert download.status_code == 200 and "sensors" not in download.json()
        r = client.post(f"{V1}/champions/{champion['id']}/replays", json={"seed": 1, "steps": 20})
        assert r.status_code == 409
        assert "SPEC v1" in r.json()["detail"] and "sensors" in r.json()["detail"]
