"""/playbacks/{id}: the result of a replay or video that took longer than its request waited, and the one
way both requests answer: from the cache, within the wait, 202 with this URL, or 503 when every slot is taken
(services/playback/jobs.py)."""

from __future__ import annotations

import asyncio
from dataclasses import dataclass

from fastapi import APIRouter, HTTPException, Path as PathParam, Request, Response, status
from fastapi.responses import JSONResponse

from api.schemas import NOT_FOUND, ReplayPublic
from services.playback.jobs import Busy, Job, PlaybackKey, PlaybackTimeout

router = APIRouter(prefix="/playbacks", tags=["champions"])
PENDING = {202: {"description": "Still being made: poll the URL in Location (and in the body)"}}
BUSY = {503: {"description": "Every replay slot is taken: retry after Retry-After seconds"}}
RETRY_S = 2


@dataclass(frozen=True)
class PlaybackResult:
    champion_id: int
    seed: int
    replay: ReplayPublic | None
    video: bytes | None = None


def _response(result: PlaybackResult, cache: str) -> Response:
    headers = {"X-Swarmevo-Cache": cache}
    if result.video is not None:
        headers["Content-Disposition"] = f'attachment; filename="champion-{result.champion_id}-seed-{result.seed}.mp4"'
        return Response(result.video, media_type="video/mp4", headers=headers)
    return JSONResponse(result.replay.model_dump(mode="json"), headers=headers)


def _pending(job: Job) -> Response:
    url = f"/api/v1/playbacks/{job.id}"
    return JSONResponse({"status": "running", "url": url}, status_code=status.HTTP_202_ACCEPTED,
                        headers={"Location": url, "Retry-After": str(RETRY_S)})


async def _finished(job: Job) -> Response:
    try:
        return _response(job.future.result(), "miss")
    except PlaybackTimeout as exc:
        raise HTTPException(status.HTTP_504_GATEWAY_TIMEOUT, str(exc)) from None


async def answer(request: Request, key: PlaybackKey, work) -> Response:
    playback = request.app.state.playback
    hit = playback.cached(key)
    if hit is not None:
        return _response(hit, "hit")
    try:
        job = playback.start(key, work)
    except Busy as exc:
        raise HTTPException(status.HTTP_503_SERVICE_UNAVAILABLE, str(exc), headers={"Retry-After": str(RETRY_S)}) from None
    wait = request.app.state.settings.playback_wait_seconds
    try:
        await asyncio.wait_for(asyncio.shield(asyncio.wrap_future(job.future)), wait)
    except asyncio.TimeoutError:
        return _pending(job)
    except Exception:  # the job's own error, raised below as the answer
        pass
    return await _finished(job)


@router.get("/{job_id}", responses={200: {"content": {"application/json": {}, "video/mp4": {}}}, **PENDING,
                                    **NOT_FOUND})
async def playback_result(request: Request, job_id: str = PathParam(pattern=r"^[0-9a-f]{32}$")) -> Response:
    """A replay's JSON or a video's MP4 once made; 202 while it is being made; 504 if it ran past its bound."""
    job = request.app.state.playback.job(job_id)
    if job is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"playback {job_id} not found (finished ones are kept a while)")
    if not job.future.done():
        return _pending(job)
    return await _finished(job)
