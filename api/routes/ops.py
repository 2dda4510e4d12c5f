"""Operations: health, Prometheus metrics, and the names the service knows."""

from __future__ import annotations

import logging

from fastapi import APIRouter, HTTPException, Request, Response, status

from api.deps import RETRY_AFTER_S, CacheDep, RepoDep, service_problem
from api.schemas import UNAVAILABLE, Health, Names, PresetCost, text
from services.es.strategy import STRATEGY_NAMES
from storage.records import STATUSES, RunStatus, StorageError
from worker.names import EXPERIMENTS, FINAL_FITNESS, PRESET_NAMES, STAGES

router = APIRouter(tags=["operations"])
log = logging.getLogger("swarmevo.api")


@router.get("/health", operation_id="health", response_model=Health, responses=UNAVAILABLE)
async def health(repo: RepoDep, cache: CacheDep, request: Request) -> Response:
    """Whether the database answers and the coordinator can write, and the schema revision: 503 naming the
    cause when not (a busy or full database, a stopped coordinator). No path or URL: the reply is public."""
    from storage.door import backend, schema_revision

    problem = service_problem(request)
    if problem:
        raise HTTPException(
            status.HTTP_503_SERVICE_UNAVAILABLE, f"degraded: {problem}", headers={"Retry-After": str(RETRY_AFTER_S)}
        )

    def read() -> str:
        return schema_revision(repo) or "none"

    try:  # the change token is a query too: a database that answers it is up (api/read_cache.py)
        return await cache.answer(
            "health", read, lambda revision: Health(status="ok", database=backend(repo), schema_revision=revision)
        )
    except StorageError:  # the database is unreachable: say so instead of a 500, and log where and why
        log.exception("health check: the database does not answer")
        raise HTTPException(
            status.HTTP_503_SERVICE_UNAVAILABLE, "database unavailable (the server's log says why)"
        ) from None


@router.get("/names", operation_id="names", response_model=Names)
async def names() -> Names:
    """Every name a request may use, from the enums the service itself uses (the dashboard's choices)."""
    return Names(
        experiments=list(EXPERIMENTS),
        fitness=list(FINAL_FITNESS),
        presets=list(PRESET_NAMES),
        tasks=list(STAGES),
        statuses=list(STATUSES),
        strategies=list(STRATEGY_NAMES),
    )


@router.get("/presets", operation_id="presets", response_model=list[PresetCost])
def presets() -> list[PresetCost]:
    """Every number of each preset (services/run/preset_table.py) and what one trial of each experiment
    costs there, in world steps (the dashboard's estimates)."""
    from services.run.preset_table import describe

    return [PresetCost(**describe(p)) for p in PRESET_NAMES]


@router.get(
    "/metrics", operation_id="metrics", response_class=Response, responses={200: {"content": text("text/plain")}}
)
def metrics(repo: RepoDep) -> Response:
    """Prometheus text format: runs by status, evaluations per second of running runs, queue depth."""
    lines = ["# HELP swarmevo_runs Runs by status.", "# TYPE swarmevo_runs gauge"]
    counts = {}
    for s in STATUSES:
        counts[s] = repo.list_runs(status=s, limit=1)[1]
        lines.append(f'swarmevo_runs{{status="{s}"}} {counts[s]}')
    running, _ = repo.list_runs(status=RunStatus.RUNNING, limit=500)
    rate = sum(r.evals_per_second or 0.0 for r in running)
    lines += [
        "# HELP swarmevo_evaluations_per_second Candidate evaluations per second over running runs.",
        "# TYPE swarmevo_evaluations_per_second gauge",
        f"swarmevo_evaluations_per_second {rate:.6g}",
        "# HELP swarmevo_queue_depth Runs waiting for a coordinator.",
        "# TYPE swarmevo_queue_depth gauge",
        f"swarmevo_queue_depth {counts[RunStatus.QUEUED]}",
    ]
    return Response("\n".join(lines) + "\n", media_type="text/plain; version=0.0.4")


@router.get(
    "/schemas/experiment",
    operation_id="experiment-schema",
    responses={200: {"content": {"application/schema+json": {}}}},
)
def experiment_schema() -> Response:
    """The JSON Schema of an experiment document (format swarmevo.experiment/1; experiments/schema.json)."""
    from services.run.documents.schema import schema_text

    return Response(schema_text(), media_type="application/schema+json")
