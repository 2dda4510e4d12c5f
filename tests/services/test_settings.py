"""The service's settings: where artefacts go, and which database URLs are taken."""

from pathlib import Path

import pytest

from services.settings import Settings, settings_from
from worker.errors import ConfigError


def test_artefacts_go_beside_the_database_unless_a_folder_is_named(tmp_path):
    assert Settings(database_url=f"sqlite:///{tmp_path}/lab/runs.db").artefacts_folder == tmp_path / "lab" / "artefacts"
    assert Settings().artefacts_folder == Path("var/artefacts")  # beside the default var/swarmevo.db
    assert (
        Settings(database_url=f"sqlite:///{tmp_path}/runs.db", artefact_dir=tmp_path / "elsewhere").artefacts_folder
        == tmp_path / "elsewhere"
    )
    assert Settings(database_url="postgresql+psycopg://lab@db.example/swarmevo").artefacts_folder == Path(
        "var/artefacts"
    )


def test_a_database_url_is_sqlite_or_postgres_and_its_password_is_never_echoed():
    assert Settings(database_url="postgresql://lab@/swarmevo?host=/run/pg").database_url.startswith("postgresql://")
    with pytest.raises(ConfigError) as err:
        settings_from(database_url="mysql://lab:hunter2@db.example/swarmevo")
    assert "sqlite:///" in str(err.value) and "hunter2" not in str(err.value)


def test_a_database_url_s_password_is_never_shown():
    from storage.door import open_repository, shown_url
    from storage.records import StorageError

    url = "postgresql+psycopg://lab:s3cr%40t@/swarmevo?host=/nonexistent/socket&password=also"
    assert "s3cr" not in shown_url(url) and "also" not in shown_url(url) and "lab" in shown_url(url)
    with pytest.raises(StorageError) as err:
        open_repository(url, busy_timeout_ms=500)
    assert "s3cr" not in str(err.value) and "also" not in str(err.value)
