"""``create_app(settings)``: the FastAPI application. Routes live under /api/v1; the dashboard at /."""

from __future__ import annotations

import logging
from pathlib import Path

from fastapi import Depends, FastAPI, Request, status
from fastapi.encoders import jsonable_encoder
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from fastapi.routing import APIRoute
from fastapi.staticfiles import StaticFiles
from starlette.exceptions import HTTPException as StarletteHTTPException

from api.deps import known_query_only
from api.guards import RequestGuards
from api.read_cache import ReadCache
from api.routes import analyses, champions, ops, playbacks, runs
from api.schemas import GUARDED
from api.streams import StreamSlots
from services.playback.jobs import Playback
from services.settings import Settings
from storage.records import NotFound, StorageError, StorageUnavailable
from storage.repository import Repository
from worker.errors import SwarmEvoError, clipped
from worker.version import SWARMEVO_VERSION

STATIC = Path(__file__).resolve().parent / "static"
RESULTS = Path(__file__).resolve().parents[1] / "docs" / "results"
MAX_ERRORS = 20
PREFIX = "/api/v1"
BUSY_TIMEOUT_MS = 5_000
"""How long a request waits for another process's lock on the database before it is answered 503: the
coordinator's writes take milliseconds, so only a foreign lock lasts this long."""
log = logging.getLogger("swarmevo.api")


REPORT_SUFFIXES = frozenset({".md", ".png", ".gif", ".svg", ".json", ".csv", ".txt", ".html"})
"""What /results serves: reports and their figures, never a database (opening one raw in the process that
holds an engine on it would drop that engine's locks: storage/engine.py)."""


class _Reports(StaticFiles):
    """The reports as files; Markdown as UTF-8 text, which a browser shows instead of downloading."""

    def lookup_path(self, path: str):
        if Path(path).suffix.lower() not in REPORT_SUFFIXES:
            return "", None  # 404, the file never opened
        return super().lookup_path(path)

    def file_response(self, full_path, stat_result, scope, status_code=200):
        response = super().file_response(full_path, stat_result, scope, status_code)
        if str(full_path).endswith(".md"):
            response.media_type = "text/plain; charset=utf-8"
            response.headers["content-type"] = "text/plain; charset=utf-8"
        return response


def _no_default_operation_id(route: APIRoute) -> str:
    """Every route names its own short operation id (``runs-create``), which generated clients turn into
    their functions' names; FastAPI's default (``create_run_api_v1_runs_post``) would change with the path."""
    raise RuntimeError(f"the route {route.path} {sorted(route.methods or ())} has no operation_id")


def create_app(settings: Settings, repo: Repository | None = None) -> FastAPI:
    if repo is None:
        from services.run.runtime import open_repository

        repo = open_repository(settings, BUSY_TIMEOUT_MS)
    app = FastAPI(
        title="swarmevo",
        version=SWARMEVO_VERSION,
        openapi_url=f"{PREFIX}/openapi.json",
        docs_url=f"{PREFIX}/docs",
        redoc_url=None,
        responses=GUARDED,
        generate_unique_id_function=_no_default_operation_id,
        # FastAPI's OpenTelemetry hooks asked the environment for providers on every request (a
        # tenth of /names' time); the service reports through /metrics instead
        telemetry={"tracing": False, "metrics": False, "logs": False, "operation_spans": False},
        description="Distributed evolution of swarm controllers: task partitioning with evolved "
        "task allocation (paper: doi 10.1007/s10015-018-0466-6).",
    )
    app.state.settings = settings
    app.state.repo = repo
    app.state.read_cache = ReadCache(repo)  # the read routes' answers while the database is unchanged
    app.state.playback = Playback(settings.max_playbacks, settings.playback_time_limit_seconds)
    app.state.service_problem = lambda: None  # what keeps the service from going on; serve sets it
    app.state.stream_slots = StreamSlots(settings.max_streams)  # the SSE routes' cap (api/streams.py)
    app.add_middleware(RequestGuards, settings=settings)
    for router in (runs.router, analyses.router, champions.router, playbacks.router, ops.router):
        app.include_router(router, prefix=PREFIX, dependencies=[Depends(known_query_only)])

    @app.exception_handler(StarletteHTTPException)
    async def _http_error(request: Request, exc: StarletteHTTPException):
        headers = dict(exc.headers or {})
        if exc.status_code == status.HTTP_405_METHOD_NOT_ALLOWED:
            # Starlette names only the first route that matched the path; list every method it has.
            methods: set[str] = set()
            for route in app.routes:
                if isinstance(route, APIRoute) and route.path_regex.match(request.url.path):
                    methods |= route.methods or set()
            headers["Allow"] = ", ".join(sorted(methods))
        return JSONResponse({"detail": exc.detail}, status_code=exc.status_code, headers=headers)

    @app.exception_handler(NotFound)
    async def _not_found(_request: Request, exc: NotFound):
        # the one place a missing run, champion or analysis becomes a 404 (the id is the caller's: clipped)
        return JSONResponse({"detail": clipped(str(exc))}, status_code=status.HTTP_404_NOT_FOUND)

    @app.exception_handler(StorageError)
    async def _storage_error(_request: Request, exc: StorageError):
        headers = {"Retry-After": "5"} if isinstance(exc, StorageUnavailable) else None
        return JSONResponse(
            {"detail": f"storage: {exc}"}, status_code=status.HTTP_503_SERVICE_UNAVAILABLE, headers=headers
        )

    @app.exception_handler(RequestValidationError)
    async def _invalid(_request: Request, exc: RequestValidationError):
        # Name what is wrong without echoing it back: an error per field of a huge body was a huge reply.
        errors = exc.errors()
        shown = [
            {
                **{k: v for k, v in e.items() if k not in ("input", "url", "ctx")},
                "loc": [clipped(x) if isinstance(x, str) else x for x in e.get("loc", ())],
            }  # keys are input too
            for e in errors[:MAX_ERRORS]
        ]
        detail = jsonable_encoder(shown)
        if len(errors) > MAX_ERRORS:
            detail.append(
                {"loc": ["body"], "msg": f"… and {len(errors) - MAX_ERRORS} more errors", "type": "value_error"}
            )
        return JSONResponse({"detail": detail}, status_code=422)

    @app.exception_handler(SwarmEvoError)
    async def _stored_data_conflict(_request: Request, exc: SwarmEvoError):
        # The request was valid (its body is checked before any route runs); what is stored does not fit
        # it: a champion evolved under SPEC v1, a malformed stored artefact, a companion champion missing.
        return JSONResponse({"detail": str(exc)}, status_code=status.HTTP_409_CONFLICT)

    @app.exception_handler(Exception)
    async def _bug(request: Request, exc: Exception):
        # Anything not raised on purpose is the server's fault: a 500 that says so, with the cause in the log.
        log.error("%s %s failed", request.method, request.url.path, exc_info=exc)
        return JSONResponse(
            {"detail": "internal server error (the server's log has the cause)"},
            status_code=status.HTTP_500_INTERNAL_SERVER_ERROR,
        )

    if RESULTS.is_dir():  # a checkout's reports, linked from the dashboard's start page (not in an install)
        app.mount("/results", _Reports(directory=RESULTS), name="results")
    if STATIC.is_dir():
        app.mount("/", StaticFiles(directory=STATIC, html=True), name="dashboard")
    return app
