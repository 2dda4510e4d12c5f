"""The version is written once, in pyproject.toml; the service and the artefacts read it from the metadata."""

import tomllib
from pathlib import Path

from api.app import create_app
from services.run import pipeline
from services.settings import Settings
from storage.memory import MemoryRepository
from worker.version import SWARMEVO_VERSION

ROOT = Path(__file__).resolve().parents[1]


def test_the_version_is_pyprojects_in_the_api_and_in_every_artefact(tmp_path):
    declared = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]
    assert SWARMEVO_VERSION == declared
    app = create_app(Settings(database_url=f"sqlite:///{tmp_path / 'v.db'}"), MemoryRepository())
    assert app.openapi()["info"]["version"] == declared
    assert pipeline.software()["swarmevo"] == declared  # what every artefact's provenance records
    written = [p for p in ROOT.rglob("*.py") if ".venv" not in p.parts and "docs" not in p.parts]
    assert not [p for p in written if f'"{declared}"' in p.read_text() and p.name != "test_version.py"]
