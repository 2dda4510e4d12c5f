"""/playbacks/{id}: the result of a replay or video that took longer than its request waited
(api/playback_answers.py)."""

from __future__ import annotations

from fastapi import APIRouter, HTTPException, Request, Response, status
from fastapi import Path as PathParam

from api.playback_answers import PENDING, finished_response, pending_response
from api.schemas import NOT_FOUND, binary

router = APIRouter(prefix="/playbacks", tags=["champions"])


@router.get(
    "/{job_id}",
    operation_id="playbacks-get",
    responses={200: {"content": {"application/json": {}, **binary("video/mp4")}}, **PENDING, **NOT_FOUND},
)
async def playback_result(request: Request, job_id: str = PathParam(pattern=r"^[0-9a-f]{32}$")) -> Response:
    """A replay's JSON or a video's MP4 once made; 202 while it is being made; 504 if it ran past its bound."""
    job = request.app.state.playback.job(job_id)
    if job is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"playback {job_id} not found (finished ones are kept a while)")
    if not job.done.is_set():
        return pending_response(job)
    return finished_response(request, job, job.champion_id)
