"""Property-based tests of the api against its own OpenAPI document (schemathesis): no 5xx, and every
response conforms to the schema (status codes, content types, bodies, headers).

The SSE route is left out: a stream on a run that never ends never ends (it is tested in test_routes.py).
The positive-data check is left out too: one rule of a run body crosses fields (λ ≥ μ, where μ may come
from the preset), which a JSON schema cannot say, so a schema-valid body can be rightly refused with 422.
"""

import tempfile
from pathlib import Path

import schemathesis
from hypothesis import HealthCheck, settings
from schemathesis.specs.openapi.checks import positive_data_acceptance

from api.app import create_app
from services.run.coordinator import Coordinator
from services.run.evaluators import LocalEvaluator
from services.run.experiment import ExperimentSpec
from services.run.submit import submit
from services.settings import Settings
from storage.engine import ensure_schema, make_engine
from storage.repository import SqlRepository

_url = f"sqlite:///{Path(tempfile.mkdtemp(prefix='swarmevo-schemathesis-')) / 's.db'}"
_engine = make_engine(_url)
ensure_schema(_engine, _url)
_repo = SqlRepository(_engine)
submit(_repo, ExperimentSpec.make("single-b", "F2", "smoke", 1))
_coordinator = Coordinator(_repo, LocalEvaluator(), lease_seconds=10)
_coordinator.serve(exit_when_idle=True)
_coordinator.join()

TOKEN = "schemathesis-token"
app = create_app(Settings(database_url=_url, api_token=TOKEN), _repo)
schema = schemathesis.openapi.from_asgi("/api/v1/openapi.json", app).exclude(path_regex=".*/events$")


@schema.parametrize()
# Derandomized: CI sees the same cases each time (seeds 1–6 were also run clean by hand).
@settings(max_examples=50, deadline=None, suppress_health_check=list(HealthCheck), derandomize=True)
def test_api_conforms_to_its_schema(case):
    # With the token: schemathesis checks on its own that leaving it out is refused.
    case.call_and_validate(headers={"Authorization": f"Bearer {TOKEN}"}, excluded_checks=[positive_data_acceptance])
