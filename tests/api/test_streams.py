"""The event streams' slots: taken before the response starts, given back however it ends, once."""

import asyncio

import pytest
from fastapi import HTTPException
from starlette.requests import ClientDisconnect

from api.streams import StreamSlots, event_stream


def _call(response, send):
    scope = {"type": "http", "method": "GET", "path": "/", "headers": [], "asgi": {"spec_version": "2.4"}}

    async def receive():
        await asyncio.sleep(3600)

    asyncio.run(response(scope, receive, send))


def test_a_full_server_refuses_a_stream_and_names_its_cap():
    slots = StreamSlots(1)
    slots.take("poll")
    with pytest.raises(HTTPException) as err:
        slots.take("poll /generations")
    assert err.value.status_code == 503 and "SWARMEVO_MAX_STREAMS" in err.value.detail
    assert err.value.headers == {"Retry-After": "5"}


def test_the_slot_comes_back_when_the_stream_ends_and_when_it_never_started():
    slots = StreamSlots(2)
    started = []

    def stream(slot):
        async def body():
            started.append(True)
            with slot:
                yield "event: end\ndata: {}\n\n"

        return body()

    sent = []

    async def send(message):
        sent.append(message["type"])

    slot = slots.take("poll")
    _call(event_stream(stream(slot), slot), send)
    assert started and slots.open == 0 and "http.response.body" in sent

    started.clear()

    async def gone(message):  # the client left before the head: the generator never runs
        raise OSError("the client is gone")

    slot = slots.take("poll")
    with pytest.raises(ClientDisconnect):  # Starlette's name for the send that failed
        _call(event_stream(stream(slot), slot), gone)
    assert not started and slots.open == 0
    slot.__exit__(None, None, None)  # given back once only
    assert slots.open == 0
