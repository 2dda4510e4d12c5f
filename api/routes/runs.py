"""/runs: submit, list, inspect, follow (generations, SSE) and cancel evolution runs."""

from __future__ import annotations

import asyncio
import csv
import io
import json
from typing import Annotated, Literal

from fastapi import APIRouter, Header, HTTPException, Query, Request, Response, status
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import StreamingResponse

from api.deps import Authorized, CacheDep, JsonBody, RepoDep, Serving, SettingsDep
from api.schemas import (
    BAD_BODY,
    NOT_FOUND,
    NOT_JSON,
    STREAMS_FULL,
    UNAUTHORIZED,
    UNAVAILABLE,
    ExperimentLiteral,
    GenerationPublic,
    GenerationsPublic,
    RunCreate,
    RunPublic,
    RunsPublic,
    text,
)
from api.streams import event_stream, last_event, stream_read, take_slot
from api.views import generation_public, run_public
from services.run.documents.compile import DocumentSpec
from services.run.experiment import ExperimentSpec
from services.run.submit import submit
from storage.records import FINAL, STATUSES
from worker.errors import ConfigError
from worker.names import PresetName
from worker.sim.config import WorldConfig

router = APIRouter(prefix="/runs", tags=["runs"])


def spec_of_body(body: RunCreate):
    if body.document is not None:
        return DocumentSpec.make(body.document, body.preset, body.seed, body.overrides.given())
    assert body.experiment is not None and body.fitness is not None  # RunCreate._one_form
    return ExperimentSpec.make(
        body.experiment,
        body.fitness,
        body.preset or PresetName.SMOKE,
        0 if body.seed is None else body.seed,
        body.overrides.given(),
    )


def field_path(field: str) -> list:
    """``tree.children[1].fitness`` as the parts of an HTTP error's ``loc``: tree, children, 1, fitness."""
    parts: list = []
    for part in field.split("."):
        name, *indices = part.replace("]", "").split("[")
        parts += [name, *(int(i) for i in indices if i.isdigit())]
    return [p for p in parts if p != ""]


@router.post(
    "",
    operation_id="runs-create",
    status_code=status.HTTP_201_CREATED,
    response_model=RunPublic,
    dependencies=[Authorized, JsonBody, Serving],
    responses={**UNAUTHORIZED, **BAD_BODY, **NOT_JSON, **UNAVAILABLE},
)
def create_run(body: RunCreate, repo: RepoDep, settings: SettingsDep) -> RunPublic:
    try:
        spec = spec_of_body(body)
    except ConfigError as exc:
        loc = [
            "body",
            *(["document"] if body.document is not None and not exc.field.startswith("overrides") else []),
            *field_path(exc.field),
        ]
        raise HTTPException(422, [{"loc": loc, "msg": exc.message, "type": "value_error"}]) from None
    # a step of a larger swarm costs more: count it in steps of the paper's 30 robots
    steps = spec.world_steps() * max(1.0, spec.world.n_robots / WorldConfig().n_robots)
    if steps > settings.max_run_world_steps:
        raise HTTPException(
            422,
            [
                {
                    "loc": ["body", "overrides"],
                    "type": "value_error",
                    "msg": f"this run takes {steps:.3g} world steps (of 30 robots), more than this "
                    f"server's SWARMEVO_MAX_RUN_WORLD_STEPS ({settings.max_run_world_steps:.3g})",
                }
            ],
        )
    return run_public(submit(repo, spec, body.name))


@router.get("", operation_id="runs-list", response_model=RunsPublic)
async def list_runs(
    repo: RepoDep,
    cache: CacheDep,
    status_: Annotated[Literal[STATUSES] | None, Query(alias="status")] = None,  # type: ignore[valid-type]
    experiment: Annotated[ExperimentLiteral | None, Query()] = None,
    limit: Annotated[int, Query(ge=1, le=500)] = 50,
    offset: Annotated[int, Query(ge=0, le=1_000_000_000)] = 0,
) -> Response:
    return await cache.answer(
        f"runs?{status_}&{experiment}&{limit}&{offset}",
        lambda: repo.list_runs(status=status_, experiment=experiment, limit=limit, offset=offset),
        lambda page: RunsPublic(data=[run_public(r) for r in page[0]], count=page[1]),
    )


@router.get("/{run_id}", operation_id="runs-get", response_model=RunPublic, responses=NOT_FOUND)
async def get_run(run_id: str, repo: RepoDep, cache: CacheDep) -> Response:
    return await cache.answer(
        f"run/{run_id}", lambda: (repo.get_run(run_id), repo.stage_sources(run_id)), lambda read: run_public(*read)
    )


@router.post(
    "/{run_id}/cancel",
    operation_id="runs-cancel",
    response_model=RunPublic,
    dependencies=[Authorized, JsonBody],
    responses={**UNAUTHORIZED, **NOT_FOUND, **NOT_JSON},
)
def cancel_run(run_id: str, repo: RepoDep) -> RunPublic:
    return run_public(repo.request_cancel(run_id))


@router.get(
    "/{run_id}/generations", operation_id="runs-generations", response_model=GenerationsPublic, responses=NOT_FOUND
)
def generations(
    run_id: str,
    repo: RepoDep,
    after: Annotated[int, Query(ge=-1, le=2**31)] = -1,
    limit: Annotated[int, Query(ge=1, le=5000)] = 1000,
) -> GenerationsPublic:
    repo.get_run(run_id)
    rows = repo.generation_metrics(run_id, after=after, limit=limit)
    return GenerationsPublic(data=[generation_public(g) for g in rows], count=len(rows))


@router.get(
    "/{run_id}/generations.csv",
    operation_id="runs-generations-csv",
    response_class=Response,
    responses={
        200: {"content": text("text/csv"), "description": "every committed generation, one row each"},
        **NOT_FOUND,
    },
)
def generations_csv(run_id: str, repo: RepoDep) -> Response:
    """Every committed generation of the run as CSV, in commit order (the columns of /generations), for
    pandas, R or a spreadsheet."""
    repo.get_run(run_id)
    out = io.StringIO()
    writer = csv.DictWriter(out, fieldnames=list(GenerationPublic.model_fields), lineterminator="\n")
    writer.writeheader()
    after = -1
    while rows := repo.generation_metrics(run_id, after=after, limit=5000):
        for g in rows:
            writer.writerow(generation_public(g).model_dump(mode="json"))
        after = rows[-1].seq
    return Response(
        out.getvalue(),
        media_type="text/csv; charset=utf-8",
        headers={"Content-Disposition": f'attachment; filename="run-{run_id}-generations.csv"'},
    )


@router.get(
    "/{run_id}/events",
    operation_id="runs-events",
    response_class=StreamingResponse,
    responses={
        200: {"content": text("text/event-stream"), "description": "Server-Sent Events"},
        400: {"description": "Last-Event-ID is not an integer"},
        **NOT_FOUND,
        **STREAMS_FULL,
    },
)
async def events(
    run_id: str,
    request: Request,
    repo: RepoDep,
    last_event_id: Annotated[str | None, Header()] = None,
    poll: Annotated[float, Query(ge=0.05, le=10)] = 0.5,
) -> StreamingResponse:
    """``generation`` events (id = the generation's seq, so ``Last-Event-ID`` resumes), ``status`` events
    when the run's status changes, and a final ``end`` event once the run is over. At most
    ``SWARMEVO_MAX_STREAMS`` streams are open at once; past that, 503 with Retry-After."""
    await run_in_threadpool(repo.get_run, run_id)
    after = last_event(last_event_id)
    slot = take_slot(request, "poll /generations")

    async def stream():
        nonlocal after
        last_status = None
        with slot:
            while True:
                rows = await stream_read(repo.generation_metrics, run_id, after, 500)
                if rows:
                    after = rows[-1].seq
                    # one write for the whole batch: a send per event cost more than the event itself
                    yield "".join(
                        f"id: {g.seq}\nevent: generation\ndata: {generation_public(g).model_dump_json()}\n\n"
                        for g in rows
                    )
                run = await stream_read(repo.get_run, run_id)
                if run.status != last_status:
                    last_status = run.status
                    yield f"event: status\ndata: {run_public(run).model_dump_json()}\n\n"
                if run.status in FINAL and not rows:
                    yield f"event: end\ndata: {json.dumps({'status': run.status})}\n\n"
                    return
                if await request.is_disconnected():
                    return
                await asyncio.sleep(poll)

    return event_stream(stream(), slot)
