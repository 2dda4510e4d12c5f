"""A running coordinator waits out a busy or full database instead of failing its runs.

Every storage call of the coordinator and of a run's checkpoint goes through ``patiently``: a call that
meets a lock held past the busy timeout, a full disk or a full quota (``StorageUnavailable``, or ENOSPC and
EDQUOT from the artefact copies) is retried with backoff. The failed transaction was rolled back, so the
retry repeats it whole, and the lease stays the coordinator's (a renewal succeeds for its owner even past
the expiry, as long as no other coordinator took the run). While a call is being retried, ``ServiceHealth``
names the cause, for ``/health`` and for submissions (503 with Retry-After).
"""

from __future__ import annotations

import errno
import logging
import threading
import time
from collections.abc import Callable
from typing import TypeVar

from storage.records import StorageUnavailable

log = logging.getLogger("swarmevo.coordinator")
T = TypeVar("T")
FIRST_DELAY, MAX_DELAY = 0.25, 15.0
_FULL = (errno.ENOSPC, errno.EDQUOT)


class Stopping(Exception):
    """The coordinator was stopped while a storage call waited: the run stays RUNNING under its lease and
    is resumed from its last committed generation by the next coordinator."""


class ServiceHealth:
    """What the coordinator cannot do right now, by the place that meets it; empty when all is well."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._problems: dict[str, tuple[str, float]] = {}

    def failing(self, where: str, cause: str) -> None:
        with self._lock:
            since = self._problems.get(where, (cause, time.monotonic()))[1]
            self._problems[where] = (cause, since)

    def recovered(self, where: str) -> None:
        with self._lock:
            self._problems.pop(where, None)

    def problem(self) -> str | None:
        """The oldest problem now unresolved, as one line, or None."""
        with self._lock:
            if not self._problems:
                return None
            where, (cause, since) = min(self._problems.items(), key=lambda kv: kv[1][1])
        return f"{cause} (the coordinator's {where} has waited {time.monotonic() - since:.0f} s)"


def transient(exc: BaseException) -> bool:
    return isinstance(exc, StorageUnavailable) or (isinstance(exc, OSError) and exc.errno in _FULL)


def patiently(call: Callable[[], T], health: ServiceHealth, where: str, stop: threading.Event) -> T:
    """``call()``, retried with backoff while it fails for a busy or full database; ``Stopping`` if the
    coordinator is stopped meanwhile. Any other error is raised at once."""
    delay = FIRST_DELAY
    key = f"{where} [{threading.current_thread().name}]"  # two stages of a run wait side by side
    try:
        while True:
            try:
                result = call()
            except Exception as exc:
                if not transient(exc):
                    raise
                cause = str(exc) if isinstance(exc, StorageUnavailable) else f"the disk is full ({exc.strerror})"
                if delay == FIRST_DELAY:
                    log.warning("%s: %s; retrying until it answers", where, cause)
                health.failing(key, cause)
                if stop.wait(delay):
                    raise Stopping(f"stopped while {where} waited: {cause}") from exc
                delay = min(2 * delay, MAX_DELAY)
                continue
            if delay != FIRST_DELAY:
                log.warning("%s: the database answers again", where)
            return result
    finally:  # however the call ends, this wait no longer holds the service up
        health.recovered(key)
