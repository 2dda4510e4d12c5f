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


class StreamSlots:
    """The server's ``SWARMEVO_MAX_STREAMS`` event-stream slots (``app.state.stream_slots``). A route takes
    one before its response starts, so a full server answers 503 with Retry-After; the stream's generator
    holds it in ``with slot:``, and the response (``event_stream(body, slot)``) gives it back when it ends
    if the generator never ran. The event loop is one thread, so the count needs no lock."""

    def __init__(self, cap: int) -> None:
        self.cap = cap
        self.open = 0

    def take(self, what: str) -> _Slot:
        """A slot, or 503 naming the cap; ``what`` says how to do without a stream."""
        if self.open >= self.cap:
            raise HTTPException(
                status.HTTP_503_SERVICE_UNAVAILABLE,
                f"{self.open} event streams are open, the most this server keeps "
                f"(SWARMEVO_MAX_STREAMS); {what} or retry later",
                headers={"Retry-After": "5"},
            )
        self.open += 1
        return _Slot(self)


class _Slot:
    """One taken slot: given back once, when the ``with`` block around the stream ends."""

    def __init__(self, slots: StreamSlots) -> None:
        self._slots: StreamSlots | None = slots

    def __enter__(self) -> _Slot:
        return self

    def __exit__(self, *exc) -> None:
        if self._slots is not None:
            self._slots.open -= 1
            self._slots = None


def take_slot(request, what: str) -> _Slot:
    """One of this app's stream slots (``StreamSlots.take``)."""
    return request.app.state.stream_slots.take(what)


class ClosingStream(StreamingResponse):
    """A stream whose generator is closed however the response ends (a HEAD stops it after the head), and
    whose slot is given back then: also when the generator never started (a client gone before the head),
    which closing it does not reach."""

    slot: _Slot | None = None

    async def __call__(self, scope, receive, send) -> None:
        try:
            await super().__call__(scope, receive, send)
        finally:
            try:
                await self.body_iterator.aclose()  # type: ignore[attr-defined]  # event_stream's is a generator
            finally:
                if self.slot is not None:
                    self.slot.__exit__(None, None, None)  # once: the generator's own exit may have given it


def event_stream(body, slot: _Slot | None = None) -> ClosingStream:
    """The SSE response of ``body`` (a generator), holding ``slot`` until the response ends."""
    response = ClosingStream(
        body, media_type="text/event-stream", headers={"Cache-Control": "no-cache", "X-Accel-Buffering": "no"}
    )
    response.slot = slot
    return response
