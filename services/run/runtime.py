"""Wiring: settings → database → repository → evaluator → coordinator, for the CLI and the api."""

from __future__ import annotations

from services.run.coordinator import Coordinator
from services.run.evaluators import evaluator_for
from services.settings import Settings, settings_from
from storage import door
from storage.engine import BUSY_TIMEOUT_MS
from storage.repository import SqlRepository


def open_repository(settings: Settings, busy_timeout_ms: int = BUSY_TIMEOUT_MS, check: bool = True) -> SqlRepository:
    """The service's repository; any problem with the database is one StorageError that says what it is.
    ``check=False`` for a second engine in a process whose first one is open: the file's check happens once,
    before any engine exists (``storage.engine.check_database``)."""
    return door.open_repository(settings.database_url, busy_timeout_ms, check)


def make_evaluator(settings: Settings):
    return evaluator_for(settings.workers, settings.ray_address, settings.ray_node_ip)


def build_coordinator(settings: Settings | None = None, check: bool = True, **flags) -> Coordinator:
    """``check=False`` beside an api whose repository already checked the file (``open_repository``)."""
    settings = settings or settings_from(**flags)
    repo = open_repository(settings, round(settings.coordinator_busy_timeout_seconds * 1000), check=check)
    coordinator = Coordinator(
        repo,
        make_evaluator(settings),
        lease_seconds=settings.lease_seconds,
        max_runs=settings.max_runs,
        artefact_dir=settings.artefacts_folder,
        stage_cache=settings.stage_cache,
        settings=settings,
    )
    return coordinator
