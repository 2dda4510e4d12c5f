"""The read routes' answers, kept while the database is unchanged.

A dashboard, a script polling its runs and a lab's monitoring all ask the same few questions again and again,
and what the database answers changes only when something is committed: a generation, a heartbeat, a
submission. So each read's records are kept under the repository's change token (storage/engine.py:
ChangeProbe) read *before* the database was: once anything is committed, by this process or another, the token
differs and the next request reads the database again. An answer is thus never older than the database was
when its request arrived. A repository without a token (the in-memory one of the tests) is read every time.

The routes that use it are ``async``: a kept answer costs no worker thread (the token is read on the event
loop, where it never waits: engine.ChangeProbe), and only a fresh one is read in the threadpool.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Callable
from typing import Any, TypeVar

from fastapi import Response
from fastapi.concurrency import run_in_threadpool
from pydantic import BaseModel

T = TypeVar("T")

MAX_RECORDS = 20_000
"""The records kept at most, counting a page as its rows (a run's is about a kilobyte): any client may page
through every limit and offset; the least recently asked read goes first."""


class ReadCache:
    def __init__(self, repo, max_records: int = MAX_RECORDS) -> None:
        self._repo = repo
        self._max_records = max_records
        self._entries: OrderedDict[str, tuple[str, object, int]] = OrderedDict()
        self._records = 0
        self._lock = threading.Lock()
        self.hits = self.misses = 0

    async def answer(self, key: str, read: Callable[[], T], render: Callable[[T], BaseModel]) -> Response:
        """``render(read())`` as JSON, ``read()``'s records from the cache while the database's token is the
        one they were kept under. ``key`` names the route and every parameter that shapes the read. What is
        kept is the records (frozen values), never the answer: ``render`` runs for every request, because an
        answer may depend on the time (a run's ETA, its heartbeat's age). Kept records cost no worker thread;
        a fresh read runs in the threadpool, as a plain route would."""
        token = await self._repo.change_token_async()  # first: a commit from here on changes the next token
        records: Any = None
        found = False
        if token is not None:
            with self._lock:
                kept = self._entries.get(key)
                if kept is not None and kept[0] == token:
                    self._entries.move_to_end(key)
                    self.hits += 1
                    records, found = kept[1], True
        if not found:
            records = await run_in_threadpool(read)
            if token is not None:
                with self._lock:
                    self.misses += 1
                    self._keep(key, token, records)
        return Response(render(records).model_dump_json().encode(), media_type="application/json")

    def _keep(self, key: str, token: str, records) -> None:
        weight = len(records[0]) + 1 if isinstance(records, tuple) and isinstance(records[0], list) else 1
        old = self._entries.pop(key, None)
        if old is not None:
            self._records -= old[2]
        self._entries[key] = (token, records, weight)
        self._records += weight
        while self._records > self._max_records:
            _, (_, _, dropped) = self._entries.popitem(last=False)
            self._records -= dropped
