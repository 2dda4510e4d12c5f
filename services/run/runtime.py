"""Wiring: settings → database → repository → evaluator → coordinator, for the CLI and the api."""

from __future__ import annotations

from services.run.coordinator import Coordinator
from services.run.evaluators import evaluator_for
from services.settings import Settings, settings_from
from sqlalchemy.exc import SQLAlchemyError

from storage.engine import BUSY_TIMEOUT_MS, check_database, ensure_schema, make_engine
from storage.records import StorageError
from storage.repository import SqlRepository


def open_repository(settings: Settings, busy_timeout_ms: int = BUSY_TIMEOUT_MS, check: bool = True) -> SqlRepository:
    """The service's repository; any problem with the database is one StorageError that says what it is.
    ``check=False`` for a second engine in a process whose first one is open: the file's check happens once,
    before any engine exists (``storage.engine.check_database``)."""
    url = settings.database_url
    if check:
        check_database(url)
    try:
        engine = make_engine(url, busy_timeout_ms)
        ensure_schema(engine, url)
    except SQLAlchemyError as exc:
        raise StorageError(f"cannot open the database {url}: {getattr(exc, 'orig', None) or exc}") from None
    return SqlRepository(engine)


def make_evaluator(settings: Settings):
    return evaluator_for(settings.workers, settings.ray_address, settings.ray_node_ip)


def build_coordinator(settings: Settings | None = None, check: bool = True, **flags) -> Coordinator:
    """``check=False`` beside an api whose repository already checked the file (``open_repository``)."""
    settings = settings or settings_from(**flags)
    repo = open_repository(settings, round(settings.coordinator_busy_timeout_seconds * 1000), check=check)
    coordinator = Coordinator(repo, make_evaluator(settings), lease_seconds=settings.lease_seconds,
                              max_runs=settings.max_runs, artefact_dir=settings.artefact_dir,
                              stage_cache=settings.stage_cache)
    coordinator.settings = settings
    return coordinator
