"""Replays and videos as bounded work: a few at once, each within a time bound, repeated ones from a cache.

A replay is a whole simulation, and a video adds its drawing and encoding: on a machine whose cores are busy
evaluating a run, one can take longer than an HTTP client waits. So each is a job: at most ``slots`` are
admitted at once (running or waiting for the one simulation this process runs at a time; one more is
``Busy``), each stops at its ``time_limit_s`` (``PlaybackTimeout``), and a finished result is kept under
its content key (the artefact's digest and its explorer's, seed, steps, every, kind) in a small LRU, so the
same request is answered from memory. The api waits a little for a job and otherwise hands out its id to
poll (``api/routes/playbacks.py``).
"""

from __future__ import annotations

import logging
import threading
import time
import uuid
from collections import OrderedDict
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

from worker.errors import ReplayError

log = logging.getLogger("swarmevo.api")

MAX_REPLAY_STEPS = 6_000
"""The paper's longest episode."""
MAX_REPLAY_FRAMES = 600
"""Frames one replay or video may record (steps // every): the api's and the CLI's bound."""


class Busy(Exception):
    """Every playback slot is taken: retry later."""


class PlaybackTimeout(ReplayError):
    """A replay ran past its time bound and was stopped."""


def frames_error(steps: int, every: int) -> str | None:
    """Why ``steps`` at ``every`` records too many frames, or None."""
    frames = steps // every
    if frames > MAX_REPLAY_FRAMES:
        return f"{steps} steps at every={every} are {frames} frames; at most {MAX_REPLAY_FRAMES} (raise every)"
    return None


@dataclass(frozen=True)
class PlaybackKey:
    kind: str  # "replay" or "video"
    artefact_sha256: str
    explorer_sha256: str | None
    seed: int
    steps: int | None
    every: int


@dataclass
class Job:
    """One admitted piece of work; its result is kept in the cache (by ``key``), not here, and its error here."""

    id: str
    key: PlaybackKey
    started: float
    done: threading.Event = field(default_factory=threading.Event)
    error: BaseException | None = None
    champion_id: int = 0
    """The champion it was asked for (several with one artefact share the job: the first names it)."""


class Playback:
    def __init__(self, slots: int = 2, time_limit_s: float = 120.0, cache_entries: int = 32) -> None:
        self.slots, self.time_limit_s, self.cache_entries = slots, time_limit_s, cache_entries
        self._pool = ThreadPoolExecutor(max_workers=slots, thread_name_prefix="playback")
        self._lock = threading.Lock()
        self._cache: OrderedDict[PlaybackKey, object] = OrderedDict()
        self._jobs: OrderedDict[str, Job] = OrderedDict()
        self._running: dict[PlaybackKey, Job] = {}

    def cached(self, key: PlaybackKey):
        with self._lock:
            return self._hit(key)

    def _hit(self, key: PlaybackKey):
        if key in self._cache:
            self._cache.move_to_end(key)
            return self._cache[key]
        return None

    def start(self, key: PlaybackKey, work: Callable[[float], object]):
        """(the cached result, None), or (None, the job computing ``work(deadline)`` for ``key``: the one
        already running for it, or a new one); ``Busy`` if every slot is taken."""
        with self._lock:
            hit = self._hit(key)
            if hit is not None:
                return hit, None
            if key in self._running:
                return None, self._running[key]
            if len(self._running) >= self.slots:
                raise Busy(f"{self.slots} replays or videos are being made; retry later")
            job = Job(uuid.uuid4().hex, key, time.monotonic())
            self._running[key] = job
            self._jobs[job.id] = job
            finished = [i for i, j in self._jobs.items() if j.done.is_set()]
            for i in finished[: max(0, len(self._jobs) - 4 * self.cache_entries)]:  # a running job is never dropped
                del self._jobs[i]
        self._pool.submit(self._run, job, work)
        return None, job

    def _run(self, job: Job, work) -> None:
        try:
            result = work(job.started + self.time_limit_s)
        except Exception as exc:  # the job's pollers get the error, without the episode's frames
            log.error("playback %s failed", job.id, exc_info=exc)
            job.error = exc.with_traceback(None)
        else:
            with self._lock:
                self._cache[job.key] = result
                while len(self._cache) > self.cache_entries:
                    self._cache.popitem(last=False)
        finally:
            with self._lock:
                self._running.pop(job.key, None)
            job.done.set()

    def job(self, job_id: str) -> Job | None:
        with self._lock:
            return self._jobs.get(job_id)
