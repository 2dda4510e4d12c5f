import pytest
from fastapi.testclient import TestClient

from api.app import create_app
from services.run.coordinator import Coordinator
from services.run.evaluators import LocalEvaluator
from services.run.experiment import ExperimentSpec
from services.run.submit import submit
from services.settings import Settings
from tests.helpers import sqlite_repository

LOOPBACK = "http://127.0.0.1"  # a server without a token answers loopback Host names only


@pytest.fixture(scope="session")
def finished(tmp_path_factory):
    """A SQLite database holding one finished composite smoke run."""
    url = f"sqlite:///{tmp_path_factory.mktemp('db') / 'api.db'}"
    repo = sqlite_repository(url)
    run = submit(repo, ExperimentSpec.make("composite", "F2", "smoke", 3), "finished")
    coordinator = Coordinator(repo, LocalEvaluator(), lease_seconds=10)
    coordinator.serve(exit_when_idle=True)
    coordinator.join()
    return url, repo, run.id


@pytest.fixture
def client(finished):
    url, repo, _ = finished
    with TestClient(create_app(Settings(database_url=url), repo), base_url=LOOPBACK) as c:
        yield c


@pytest.fixture
def token_client(finished):
    url, repo, _ = finished
    with TestClient(create_app(Settings(database_url=url, api_token="s3cret"), repo), base_url=LOOPBACK) as c:
        yield c
