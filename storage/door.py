"""The one way into a database from outside ``storage/``: open a repository, upgrade a schema, read its
revision. Every driver error comes out as a StorageError that says what it is (the rest of the project
never sees SQLAlchemy; pyproject.toml's import-linter contract says so)."""

from __future__ import annotations

from contextlib import contextmanager
from pathlib import Path
from typing import Literal

from alembic.util import CommandError
from sqlalchemy.exc import SQLAlchemyError

from storage.copy import CopyReport, copy_all, require_head
from storage.engine import (
    BUSY_TIMEOUT_MS,
    check_database,
    current_revision,
    ensure_schema,
    head_revision,
    in_memory,
    is_postgres,
    make_engine,
    shown_url,
    upgrade,
)
from storage.records import StorageError
from storage.repository import Repository, SqlRepository, utcnow


@contextmanager
def _as_storage_error(what: str):
    try:
        yield
    except SQLAlchemyError as exc:
        raise StorageError(f"{what}: {getattr(exc, 'orig', None) or exc}") from None
    except CommandError as exc:  # e.g. a database made by a newer swarmevo, at a revision this one lacks
        raise StorageError(f"{what}: {exc}; this swarmevo's newest schema is {head_revision()}") from None


def open_repository(
    url: str,
    busy_timeout_ms: int = BUSY_TIMEOUT_MS,
    check: bool = True,
    upgrade_old: bool = False,
    log=None,
    create_if_empty: bool = True,
) -> SqlRepository:
    """The repository on ``url``, its schema created if the database is empty (unless not
    ``create_if_empty``: a reader's, such as ``export``, which must not make a database of a stray file).
    ``check``: the file is checked first (``check_database``; once per process, before any engine on it
    exists). ``upgrade_old``: a database of an earlier schema is upgraded (a folder's own database, as
    ``analyze`` and the comparison keep); else it is refused with the command that upgrades it."""
    if check:
        check_database(url)
    with _as_storage_error(f"cannot open the database {shown_url(url)}"):
        engine = make_engine(url, busy_timeout_ms)
        revision = current_revision(engine)
        if upgrade_old and revision not in (None, head_revision()):
            if log is not None:
                log(f"upgrading {shown_url(url)} from schema {revision} to {head_revision()}")
            upgrade(url)
        ensure_schema(engine, url, create_if_empty=create_if_empty)
    return SqlRepository(engine)


def upgrade_database(url: str) -> str:
    """Migrate the database at ``url`` to this swarmevo's schema; returns the revision."""
    if in_memory(url):
        raise StorageError(
            f"{url} is an in-memory database: an upgrade of it would vanish with this command; "
            "give the service's database file"
        )
    with _as_storage_error(f"cannot upgrade {shown_url(url)}"):
        return upgrade(url)


DatabaseKind = Literal["sqlite", "postgresql", "memory"]


def schema_revision(repo: Repository) -> str | None:
    """The schema's revision (None before the first migration), "memory" for a repository without one."""
    engine = getattr(repo, "engine", None)
    if engine is None:
        return "memory"
    with _as_storage_error("cannot read the schema revision"):
        return current_revision(engine)


def backend(repo: Repository) -> DatabaseKind:
    """What a repository keeps its data in, for /health: sqlite, postgresql or memory."""
    engine = getattr(repo, "engine", None)
    if engine is None:
        return "memory"
    return "postgresql" if engine.dialect.name == "postgresql" else "sqlite"  # the two backends of engine.py


def database_url(where: str) -> str:
    """A URL as given, or a plain file path as the SQLite database in it (``db copy runs.db postgresql://…``)."""
    return where if "://" in where else f"sqlite:///{where}"


def copy_database(source_url: str, destination_url: str, log=None) -> CopyReport:
    """Every row of the database at ``source_url`` into the empty one at ``destination_url`` (created at this
    swarmevo's schema if need be), checked by count and content hash before it is committed
    (storage/copy.py). The source is only read."""
    if _same_database(source_url, destination_url):
        raise StorageError(f"the source and the destination are the same database ({shown_url(source_url)})")
    for url in (source_url, destination_url):
        if in_memory(url):
            raise StorageError(f"{url} is an in-memory database: give a file or a PostgreSQL URL")
    path = source_url.split("///", 1)[1] if "///" in source_url else ""
    if not is_postgres(source_url) and not Path(path.split("?")[0]).is_file():
        raise StorageError(f"the source database {path} does not exist")
    check_database(source_url)
    check_database(destination_url)
    with _as_storage_error(f"cannot open the source {shown_url(source_url)}"):
        source = make_engine(source_url)
        require_head(source, source_url, "source")  # before a destination is made for nothing
    try:
        with _as_storage_error(f"cannot open the destination {shown_url(destination_url)}"):
            destination = make_engine(destination_url)
            ensure_schema(destination, destination_url)
        try:
            return copy_all(source, source_url, destination, destination_url, utcnow(), log)
        finally:
            destination.dispose()
    finally:
        source.dispose()


def _same_database(a: str, b: str) -> bool:
    if is_postgres(a) or is_postgres(b):
        return a == b
    paths = [Path((u.split("///", 1)[1] if "///" in u else "").split("?")[0]) for u in (a, b)]
    return all(p.exists() for p in paths) and paths[0].resolve() == paths[1].resolve() or paths[0] == paths[1]
