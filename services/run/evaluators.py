"""The Evaluator seam: one call evaluates a batch of genomes; Local and Ray return identical results.

``RayEvaluator`` puts the spec in the object store once per batch (one batch is one generation), cuts the
batch into tasks (chunks of candidates when episodes are short, single episodes when the candidates are
too few to fill the workers: ``services/run/granularity.py``), collects with ``ray.wait`` and puts results
back in index and episode order. A task whose worker died is resubmitted, up to ``max_attempts``; one
that keeps failing comes back as failed candidates (NaN fitness, with the error), which the ES never
selects.
"""

from __future__ import annotations

import logging
import math
import os
import threading
import time
from collections.abc import Callable
from typing import Protocol

import numpy as np

from services.loopback import keep_ray_on_loopback  # first: before anything imports ray
from services.run.granularity import TaskPlan, plan_tasks, task_units
from worker.evaluate import CandidateResult, EvalSpec, evaluate, merge
from worker.heap import settle

log = logging.getLogger("swarmevo.evaluators")

# A rough cost of one world step, for sizing chunks and estimating durations (see `swarmevo bench sim`).
STEP_SECONDS_ESTIMATE = 120e-6


class Evaluator(Protocol):
    workers: int

    def evaluate_batch(
        self, genomes: np.ndarray, spec: EvalSpec, seeds: np.ndarray, stop: Callable[[], None] | None = None
    ) -> list[CandidateResult]:
        """``stop`` is called every second or so while the batch runs; what it raises (the run was
        cancelled, its lease lost) ends the batch at once, its tasks cancelled, and propagates."""
        ...


class LocalEvaluator:
    """In this process, one candidate after the other (``stop`` is called between candidates)."""

    workers = 1

    def __init__(self) -> None:
        self.compute_seconds = 0.0

    def evaluate_batch(self, genomes, spec, seeds, stop=None):
        t0 = time.perf_counter()
        try:
            if stop is None:
                out = evaluate(genomes, spec, seeds)
            else:
                seeds = np.asarray(seeds)
                out = []
                for i in range(len(genomes)):
                    stop()
                    out += evaluate(genomes[i : i + 1], spec, seeds[i : i + 1] if seeds.ndim == 2 else seeds)
            settle()  # as a Ray worker does after its first chunk (worker/heap.py)
            return out
        finally:
            self.compute_seconds += time.perf_counter() - t0


def evaluator_for(workers: int | None, address: str | None = None, node_ip: str | None = None):
    """Where candidates are evaluated: on Ray for more than one worker (None: every CPU) or a cluster
    (``address`` or ``RAY_ADDRESS``), else in this process."""
    if address or os.environ.get("RAY_ADDRESS") or (workers or 2) > 1:
        connect_ray(workers, address, node_ip)
        return RayEvaluator(workers)
    return LocalEvaluator()


def connect_ray(workers: int | None = None, address: str | None = None, node_ip: str | None = None) -> None:
    """Join ``address`` (or ``RAY_ADDRESS``) if given, else start a fresh local Ray on 127.0.0.1.

    Joining needs a Ray node on this machine (the compose file's coordinator starts a zero-CPU one);
    ``node_ip`` names it where it cannot be detected, as with several loopback nodes on one machine.
    """
    import ray

    keep_ray_on_loopback()  # in case the variables were unset since services.loopback was imported
    if ray.is_initialized():
        return
    address = address or os.environ.get("RAY_ADDRESS")
    if address:
        extra = {"_node_ip_address": node_ip} if node_ip else {}
        ray.init(address=address, log_to_driver=False, **extra)
    else:
        ray.init(
            address="local",
            num_cpus=workers or os.cpu_count() or 1,
            include_dashboard=False,
            _node_ip_address="127.0.0.1",
            log_to_driver=False,
        )


class RayEvaluator:
    """Evaluates on Ray. Thread-safe: several runs (or the two middle stages of one) may call it at once,
    and then share the workers fairly: each batch keeps at most its share of the workers busy, so a large
    batch submitted first cannot hold the cluster until it is done."""

    def __init__(
        self,
        workers: int | None = None,
        max_attempts: int = 3,
        chunk_seconds: float = 0.25,
        task_timeout: float | None = None,
        episodes_per_task: int | None = None,
    ) -> None:
        import ray

        if not ray.is_initialized():
            connect_ray(workers)
        self._ray = ray
        self.workers = int(workers or ray.cluster_resources().get("CPU", 1))
        self.max_attempts = max_attempts
        self.chunk_seconds = chunk_seconds
        self.task_timeout = task_timeout
        """Seconds one task may run; None: 20× its estimated cost plus a minute."""
        self.episodes_per_task = episodes_per_task
        """Fix the cut to one candidate and this many episodes per task; None: ``plan_tasks`` chooses."""
        self.compute_seconds = 0.0
        self.placements: set[str] = set()
        self.busy: dict[str, float] = {}
        """Compute seconds per worker process, and the wall-clock end of its last task (for the bench)."""
        self.last_end: dict[str, float] = {}
        self._lock = threading.Lock()
        self._active = 0
        self._spec_refs: dict[int, tuple[EvalSpec, object]] = {}

    def chunk_size(self, n_candidates: int, spec: EvalSpec, episodes: int) -> int:
        return self.task_plan(n_candidates, spec, episodes).candidates_per_task

    def task_plan(self, n_candidates: int, spec: EvalSpec, episodes: int) -> TaskPlan:
        """How this batch is cut into tasks, for the workers this batch may use now."""
        if self.episodes_per_task is not None:  # fixed by the caller (tests of the cut's invariance)
            e = self.episodes_per_task
            return TaskPlan(1, e, n_candidates * math.ceil(episodes / e), 0.0)
        return plan_tasks(n_candidates, episodes, self._share(), spec.steps * STEP_SECONDS_ESTIMATE, self.chunk_seconds)

    def _spec_ref(self, spec: EvalSpec):
        with self._lock:
            cached = self._spec_refs.get(id(spec))
            if cached is None or cached[0] is not spec:
                cached = (spec, self._ray.put(spec))
                self._spec_refs[id(spec)] = cached
                if len(self._spec_refs) > 16:
                    self._spec_refs.pop(next(iter(self._spec_refs)))
            return cached[1]

    def _share(self) -> int:
        with self._lock:
            return max(1, self.workers // max(1, self._active))

    def evaluate_batch(self, genomes, spec, seeds, stop=None):
        """Scheduling: keep one task queued behind each running one, within this batch's share of the
        workers, until every unit has a result; ``_Batch`` does the bookkeeping and the retries."""
        genomes = np.asarray(genomes, dtype=np.float64)
        seeds = np.asarray(seeds)
        with self._lock:
            self._active += 1
        try:  # from here on this batch holds a share of the workers
            plan = self.task_plan(len(genomes), spec, seeds.shape[-1])
            batch = _Batch(self, plan, genomes, seeds, self._spec_ref(spec), spec)
            while batch.unfinished():
                if stop is not None:
                    batch.check(stop)
                # One task queued behind each running one: a worker that finishes starts the next at once,
                # instead of idling through the driver's wait, get and submit (2 % of the allocation stage).
                batch.fill(2 * self._share())
                ready, _ = self._ray.wait(list(batch.pending), num_returns=1, timeout=1.0)
                batch.expire(ready, time.monotonic())
                for ref in ready:
                    batch.collect(ref)
        finally:
            with self._lock:
                self._active -= 1
        log.info(
            "batch of %d candidates in %d tasks (%s) on nodes %s",
            len(genomes),
            plan.tasks,
            plan.describe(),
            ",".join(sorted(batch.nodes)),
        )
        return batch.results()

    def _record(self, seconds: float, where: str, ended: float) -> None:
        with self._lock:
            self.compute_seconds += seconds
            self.placements.add(where)
            self.busy[where] = self.busy.get(where, 0.0) + seconds
            self.last_end[where] = max(self.last_end.get(where, 0.0), ended)


class _Batch:
    """One batch's tasks on Ray: the units still to submit, the ones running, and each candidate's results.

    A unit is (first candidate, candidates, first episode, episodes); ``parts[i][e]`` is candidate i's
    result for its episodes from e on, merged in episode order at the end. A unit whose task timed out or
    whose worker was lost goes back to the front of the queue, up to the evaluator's ``max_attempts``; one
    whose evaluation raised, or that ran out of attempts, becomes failed candidates (NaN, with the error).
    """

    def __init__(self, evaluator: RayEvaluator, plan: TaskPlan, genomes, seeds, spec_ref, spec: EvalSpec) -> None:
        from worker.ray_tasks import evaluate_chunk

        self._evaluator = evaluator
        self._ray = evaluator._ray
        self._genomes, self._seeds, self._spec_ref = genomes, seeds, spec_ref
        self._task = evaluate_chunk.options(max_retries=0)
        size, per = plan.candidates_per_task, plan.episodes_per_task
        self.timeout = evaluator.task_timeout or 20 * size * spec.steps * per * STEP_SECONDS_ESTIMATE + 60
        self.waiting = [(unit, 1) for unit in task_units(plan, len(genomes), seeds.shape[-1])]
        self.pending: dict = {}
        self.parts: list[dict[int, CandidateResult]] = [{} for _ in range(len(genomes))]
        self.nodes: set[str] = set()

    def unfinished(self) -> bool:
        return bool(self.waiting or self.pending)

    def check(self, stop: Callable[[], None]) -> None:
        """``stop()``; what it raises ends the batch, its running tasks cancelled so the workers are free
        now, not when the tasks end."""
        try:
            stop()
        except BaseException:
            for ref in self.pending:
                self._ray.cancel(ref, force=True)
            raise

    def fill(self, running: int) -> None:
        while self.waiting and len(self.pending) < running:
            unit, attempt = self.waiting.pop(0)
            self.pending[self._submit(unit)] = (unit, attempt, time.monotonic())

    def _submit(self, unit):
        start, n, first, u = unit
        seeds = self._seeds
        part = seeds[start : start + n, first : first + u] if seeds.ndim == 2 else seeds[first : first + u]
        return self._task.remote(self._spec_ref, self._genomes[start : start + n], part, start)

    def expire(self, ready, now: float) -> None:
        """Cancel and retry every task that has run past the time-out without a result."""
        for ref, (unit, attempt, since) in list(self.pending.items()):
            if ref not in ready and now - since > self.timeout:
                self._ray.cancel(ref, force=True)
                self.pending.pop(ref)
                self._retry(unit, attempt, f"timed out after {self.timeout:.0f} s")

    def collect(self, ref) -> None:
        ray = self._ray
        unit, attempt, _ = self.pending.pop(ref)
        try:
            s, chunk, seconds, where, ended = ray.get(ref)
        except ray.exceptions.RayTaskError as exc:  # the evaluation itself raised: do not resubmit
            self._fail(unit, str(exc.cause if exc.cause else exc))
            return
        except ray.exceptions.RayError as exc:  # a worker or node died, an object was lost
            log.warning("task at %s lost (attempt %d): %s", unit, attempt, type(exc).__name__)
            self._retry(unit, attempt, f"worker lost {attempt} times: {type(exc).__name__}")
            return
        self._evaluator._record(seconds, where, ended)
        for i, result in enumerate(chunk):
            self.parts[s + i][unit[2]] = result
        self.nodes.add(where.split(":", 1)[0])

    def _retry(self, unit, attempt: int, reason: str) -> None:
        if attempt < self._evaluator.max_attempts:
            self.waiting.insert(0, (unit, attempt + 1))
        else:
            self._fail(unit, reason)

    def _fail(self, unit, message: str) -> None:
        start, n, first, _ = unit
        for i in range(start, start + n):
            self.parts[i][first] = CandidateResult(math.nan, (), (), error=message)

    def results(self) -> list[CandidateResult]:
        return [merge([p[e] for e in sorted(p)]) for p in self.parts]
