"""Wiring: settings → database → repository → evaluator → coordinator, for the CLI and the api."""

from __future__ import annotations

from services.coordinator import Coordinator
from services.evaluators import LocalEvaluator, RayEvaluator, connect_ray
from services.settings import Settings, settings_from
from storage.engine import ensure_schema, make_engine
from storage.repository import SqlRepository


def open_repository(settings: Settings) -> SqlRepository:
    engine = make_engine(settings.database_url)
    ensure_schema(engine, settings.database_url)
    return SqlRepository(engine)


def make_evaluator(settings: Settings):
    if settings.ray_address or (settings.workers or 2) > 1:
        connect_ray(settings.workers, settings.ray_address, settings.ray_node_ip)
        return RayEvaluator(settings.workers)
    return LocalEvaluator()


def build_coordinator(settings: Settings | None = None, **flags) -> Coordinator:
    settings = settings or settings_from(**flags)
    repo = open_repository(settings)
    coordinator = Coordinator(repo, make_evaluator(settings), lease_seconds=settings.lease_seconds,
                              max_runs=settings.max_runs, artefact_dir=settings.artefact_dir)
    coordinator.settings = settings
    return coordinator
