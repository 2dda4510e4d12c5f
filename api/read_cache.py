"""The read routes' answers, kept while the database is unchanged.

A dashboard, a script polling its runs and a lab's monitoring all ask the same few questions again and again,
and the answer changes only when something is committed: a generation, a heartbeat, a submission. So each
answer is kept as the bytes sent, under the repository's change token (storage/engine.py: ChangeProbe) read
*before* the database was: once anything is committed, by this process or another, the token differs and the
next request reads the database again. An answer is thus never older than the database was when its request
arrived. A repository without a token (the in-memory one of the tests) is read every time.

The routes that use it are ``async``: a kept answer costs no worker thread (the token is read on the event
loop, where it never waits: engine.ChangeProbe), and only a fresh one is read in the threadpool.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from typing import Callable

from fastapi import Response
from fastapi.concurrency import run_in_threadpool
from pydantic import BaseModel

MAX_BYTES = 16 * 2**20
"""The answers kept at most, in bytes: some hundreds of list pages; the least recently asked goes first."""


class ReadCache:
    def __init__(self, repo, max_bytes: int = MAX_BYTES) -> None:
        self._repo = repo
        self._max_bytes = max_bytes
        self._entries: OrderedDict[str, tuple[str, bytes]] = OrderedDict()
        self._bytes = 0
        self._lock = threading.Lock()
        self.hits = self.misses = 0

    async def answer(self, key: str, compute: Callable[[], BaseModel]) -> Response:
        """The JSON of ``compute()``, from the cache while the database's token is the one it was kept under.
        ``key`` names the route and every parameter that shapes the answer. A kept answer is sent from the
        event loop; a fresh one is read in a worker thread, as a plain route would."""
        token = await self._repo.change_token_async()  # first: a commit from here on changes the next token
        if token is not None:
            with self._lock:
                kept = self._entries.get(key)
                if kept is not None and kept[0] == token:
                    self._entries.move_to_end(key)
                    self.hits += 1
                    return _json(kept[1])
        body = await run_in_threadpool(lambda: compute().model_dump_json().encode())
        if token is not None:
            with self._lock:
                self.misses += 1
                self._keep(key, token, body)
        return _json(body)

    def _keep(self, key: str, token: str, body: bytes) -> None:
        old = self._entries.pop(key, None)
        if old is not None:
            self._bytes -= len(old[1])
        if len(body) > self._max_bytes:
            return
        self._entries[key] = (token, body)
        self._bytes += len(body)
        while self._bytes > self._max_bytes:
            _, (_, dropped) = self._entries.popitem(last=False)
            self._bytes -= len(dropped)


def _json(body: bytes) -> Response:
    return Response(body, media_type="application/json")
