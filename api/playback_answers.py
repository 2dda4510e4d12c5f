"""How a replay or video request is answered (services/playback/jobs.py): from the cache, with the result
within the server's wait, 202 with the URL to poll (``GET /playbacks/{id}``), or 503 when every slot is
taken. The cache holds the episode (steps, metrics, trajectory) or the video, not who asked for it."""

from __future__ import annotations

import asyncio
import time

from fastapi import HTTPException, Request, Response, status
from fastapi.responses import JSONResponse

from api.schemas import ReplayPublic, Responses
from services.playback.jobs import Busy, Job, PlaybackKey, PlaybackTimeout
from worker.errors import SwarmEvoError

RETRY_S = 2
PENDING: Responses = {202: {"description": "Still being made: poll the URL in Location (and in the body)"}}
BUSY: Responses = {503: {"description": "Every replay slot is taken: retry after Retry-After seconds"}}


def result_response(key: PlaybackKey, champion_id: int, result, cache: str) -> Response:
    headers = {"X-Swarmevo-Cache": cache}
    if key.kind == "video":
        headers["Content-Disposition"] = f'attachment; filename="champion-{champion_id}-seed-{key.seed}.mp4"'
        return Response(result, media_type="video/mp4", headers=headers)
    steps, metrics, trajectory = result
    body = ReplayPublic(champion_id=champion_id, seed=key.seed, steps=steps, metrics=metrics, trajectory=trajectory)
    return JSONResponse(body.model_dump(mode="json"), headers=headers)


def pending_response(job: Job) -> Response:
    url = f"/api/v1/playbacks/{job.id}"
    return JSONResponse(
        {"status": "running", "url": url},
        status_code=status.HTTP_202_ACCEPTED,
        headers={"Location": url, "Retry-After": str(RETRY_S)},
    )


def finished_response(request: Request, job: Job, champion_id: int) -> Response:
    if job.error is not None:  # answered afresh each time: the stored error is shared by every poller
        if isinstance(job.error, PlaybackTimeout):
            raise HTTPException(status.HTTP_504_GATEWAY_TIMEOUT, str(job.error))
        if isinstance(job.error, SwarmEvoError):  # what is stored does not fit the request (SPEC v1, …)
            raise HTTPException(status.HTTP_409_CONFLICT, str(job.error))
        raise HTTPException(
            status.HTTP_500_INTERNAL_SERVER_ERROR, "internal server error (the server's log has the cause)"
        )
    result = request.app.state.playback.cached(job.key)
    if result is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, "this playback's result has left the cache; ask for it again")
    return result_response(job.key, champion_id, result, "miss")


async def answer(request: Request, key: PlaybackKey, champion_id: int, work) -> Response:
    playback = request.app.state.playback
    try:
        hit, job = playback.start(key, work)
    except Busy as exc:
        raise HTTPException(
            status.HTTP_503_SERVICE_UNAVAILABLE, str(exc), headers={"Retry-After": str(RETRY_S)}
        ) from None
    if job is None:
        return result_response(key, champion_id, hit, "hit")
    job.champion_id = job.champion_id or champion_id  # for its pollers
    deadline = time.monotonic() + request.app.state.settings.playback_wait_seconds
    while not job.done.is_set() and time.monotonic() < deadline:  # no thread held per waiting request
        await asyncio.sleep(0.05)
    return finished_response(request, job, champion_id) if job.done.is_set() else pending_response(job)
