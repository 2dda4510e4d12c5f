"""What the event streams (Server-Sent Events of runs and analyses) share: their own threads for reads, the
cap on open streams, Last-Event-ID, and a response that gives its slot back however it ends."""

from __future__ import annotations

from functools import partial

import anyio
from fastapi import HTTPException, status
from fastapi.responses import StreamingResponse

STREAM_THREADS = 4
"""Threads the open event streams share for their reads: however many streams are open, the other routes
keep the rest of the thread pool (with every stream in the common pool, /runs waited seconds behind them)."""
_stream_reads = anyio.CapacityLimiter(STREAM_THREADS)


async def stream_read(fn, *args):
    return await anyio.to_thread.run_sync(partial(fn, *args), limiter=_stream_reads)


def last_event(last_event_id: str | None) -> int:
    """The seq a stream resumes after: Last-Event-ID, or -1 for the start."""
    try:
        after = int(last_event_id) if last_event_id not in (None, "") else -1
        if not -1 <= after <= 2**31:
            raise ValueError
    except ValueError:
        raise HTTPException(status.HTTP_400_BAD_REQUEST, "Last-Event-ID must be an integer in -1..2**31") from None
    return after


def take_slot(request, settings, what: str) -> None:
    """One of the server's SWARMEVO_MAX_STREAMS stream slots, or 503 with Retry-After; ``what`` says how to
    do without one."""
    open_streams = request.app.state.open_streams
    if open_streams[0] >= settings.max_streams:
        raise HTTPException(
            status.HTTP_503_SERVICE_UNAVAILABLE,
            f"{open_streams[0]} event streams are open, the most this server keeps "
            f"(SWARMEVO_MAX_STREAMS); {what} or retry later",
            headers={"Retry-After": "5"},
        )
    open_streams[0] += 1  # the event loop is one thread: no lock needed


def give_slot(request) -> None:
    request.app.state.open_streams[0] -= 1


class ClosingStream(StreamingResponse):
    """A stream whose generator is closed however the response ends (a HEAD stops it after the head), so
    that its stream slot is given back at once, not when the garbage collector finds the generator."""

    async def __call__(self, scope, receive, send) -> None:
        try:
            await super().__call__(scope, receive, send)
        finally:
            await self.body_iterator.aclose()  # type: ignore[attr-defined]  # event_stream's is a generator


def event_stream(body) -> ClosingStream:
    return ClosingStream(
        body, media_type="text/event-stream", headers={"Cache-Control": "no-cache", "X-Accel-Buffering": "no"}
    )
