"""/analyses: stored champions × a grid of conditions (SPEC §10) × layouts, bounded like a run: submit, list,
inspect, follow (SSE), cancel, and the plots of a finished one."""

from __future__ import annotations

import asyncio
import json
from typing import Annotated, Literal

from fastapi import APIRouter, Header, HTTPException, Query, Request, status
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import Response, StreamingResponse

from api.deps import Authorized, JsonBody, RepoDep, Serving, SettingsDep
from api.routes.runs import field_path
from api.schemas import (
    BAD_BODY,
    NOT_FOUND,
    NOT_JSON,
    STREAMS_FULL,
    UNAUTHORIZED,
    UNAVAILABLE,
    AnalysesPublic,
    AnalysisCreate,
    AnalysisPublic,
    binary,
    text,
)
from api.streams import event_stream, last_event, stream_read, take_slot
from api.views import analysis_public
from services.analysis.submit import spec_of_champions, submit_analysis
from services.analysis.summary import DIMENSIONS, varied
from storage.records import FINAL, STATUSES
from worker.errors import ConfigError, shown

router = APIRouter(prefix="/analyses", tags=["analyses"])
PREFIX = "/api/v1"


@router.post(
    "",
    operation_id="analyses-create",
    status_code=status.HTTP_201_CREATED,
    response_model=AnalysisPublic,
    dependencies=[Authorized, JsonBody, Serving],
    responses={**UNAUTHORIZED, **BAD_BODY, **NOT_JSON, **UNAVAILABLE},
)
def create_analysis(body: AnalysisCreate, repo: RepoDep, settings: SettingsDep) -> AnalysisPublic:
    try:
        spec = spec_of_champions(
            repo, body.champions, body.grid.model_dump(), body.layouts, body.layout_seed, body.steps
        )
        steps = spec.world_steps()
        if steps > settings.max_run_world_steps:
            raise ConfigError(
                "",
                f"this analysis takes {steps:.3g} world steps (of 30 robots), more than this "
                f"server's SWARMEVO_MAX_RUN_WORLD_STEPS ({settings.max_run_world_steps:.3g})",
            )
        return analysis_public(submit_analysis(repo, spec, body.name), PREFIX)
    except ConfigError as exc:
        raise HTTPException(
            422, [{"loc": ["body", *field_path(exc.field)], "msg": exc.message, "type": "value_error"}]
        ) from None


@router.get("", operation_id="analyses-list", response_model=AnalysesPublic)
def list_analyses(
    repo: RepoDep,
    status_: Annotated[Literal[STATUSES] | None, Query(alias="status")] = None,  # type: ignore[valid-type]
    limit: Annotated[int, Query(ge=1, le=500)] = 50,
    offset: Annotated[int, Query(ge=0, le=1_000_000_000)] = 0,
) -> AnalysesPublic:
    rows, count = repo.list_analyses(status=status_, limit=limit, offset=offset)
    return AnalysesPublic(data=[analysis_public(a, PREFIX, with_summary=False) for a in rows], count=count)


@router.get("/{analysis_id}", operation_id="analyses-get", response_model=AnalysisPublic, responses=NOT_FOUND)
def get_analysis(analysis_id: str, repo: RepoDep) -> AnalysisPublic:
    return analysis_public(repo.get_analysis(analysis_id), PREFIX)


@router.post(
    "/{analysis_id}/cancel",
    operation_id="analyses-cancel",
    response_model=AnalysisPublic,
    dependencies=[Authorized, JsonBody],
    responses={**UNAUTHORIZED, **NOT_FOUND, **NOT_JSON},
)
def cancel_analysis(analysis_id: str, repo: RepoDep) -> AnalysisPublic:
    return analysis_public(repo.request_analysis_cancel(analysis_id), PREFIX)


@router.get(
    "/{analysis_id}/plots/{dimension}.png",
    operation_id="analyses-plot",
    response_class=Response,
    responses={200: {"content": binary("image/png")}, **NOT_FOUND},
)
def analysis_plot(analysis_id: str, dimension: Literal[tuple(DIMENSIONS)], repo: RepoDep) -> Response:  # type: ignore[valid-type]
    a = repo.get_analysis(analysis_id)
    if not a.summary or dimension not in varied(a.summary):
        raise HTTPException(
            status.HTTP_404_NOT_FOUND,
            f"analysis {shown(analysis_id)} has no plot of {dimension} (not finished, or the dimension was not varied)",
        )
    from services.analysis.report import plot_png  # matplotlib, loaded by the first plot asked for, not at start

    return Response(plot_png(a.summary, dimension), media_type="image/png")


@router.get(
    "/{analysis_id}/events",
    operation_id="analyses-events",
    response_class=StreamingResponse,
    responses={
        200: {"content": text("text/event-stream"), "description": "Server-Sent Events"},
        400: {"description": "Last-Event-ID is not an integer"},
        **NOT_FOUND,
        **STREAMS_FULL,
    },
)
async def events(
    analysis_id: str,
    request: Request,
    repo: RepoDep,
    last_event_id: Annotated[str | None, Header()] = None,
    poll: Annotated[float, Query(ge=0.05, le=10)] = 0.5,
) -> StreamingResponse:
    """``cell`` events as cells are recorded (id = the cell's seq, so ``Last-Event-ID`` resumes; data: the
    champion, the condition and its means), ``status`` events with the analysis's progress when it changes,
    and a final ``end`` event. At most ``SWARMEVO_MAX_STREAMS`` streams (the runs' too) are open at once."""
    await run_in_threadpool(repo.get_analysis, analysis_id)
    after = last_event(last_event_id)
    slot = take_slot(request, "poll the analysis")

    async def stream():
        nonlocal after
        last = None
        with slot:
            while True:
                cells = await stream_read(repo.analysis_cells, analysis_id, after)
                if cells:
                    after = cells[-1].seq
                    yield "".join(f"id: {c.seq}\nevent: cell\ndata: {json.dumps(_cell_event(c))}\n\n" for c in cells)
                a = await stream_read(repo.get_analysis, analysis_id)
                state = (a.status, a.cells_done)
                if state != last:
                    last = state
                    yield f"event: status\ndata: {analysis_public(a, PREFIX, with_summary=False).model_dump_json()}\n\n"
                if a.status in FINAL and not cells:
                    yield f"event: end\ndata: {json.dumps({'status': a.status})}\n\n"
                    return
                if await request.is_disconnected():
                    return
                await asyncio.sleep(poll)

    return event_stream(stream(), slot)


def _cell_event(c) -> dict:
    n = max(len(c.episodes), 1)
    return {
        "seq": c.seq,
        "champion": c.champion,
        "condition": c.condition,
        "resources_collected": sum(e.get("resources_collected", 0) for e in c.episodes) / n,
        "packages_unpacked": sum(e.get("packages_unpacked", 0) for e in c.episodes) / n,
    }
