"""The coordinator: claims queued runs (or runs whose lease expired), runs them to the end, and keeps
their leases alive. One coordinator per database; several runs at once share the evaluator's workers.

Crash safety comes from the checkpoint (services/run/sql_store.py): offspring are written before they are
dispatched, results as they are collected, and each generation in one transaction; a coordinator that
restarts after the lease expired picks the run up at its last committed generation, and because every draw
is keyed by (stage, generation), it ends exactly where an uninterrupted run would.
"""

from __future__ import annotations

import logging
import os
import socket
import threading
import uuid
from collections.abc import Callable

from services.analysis.runner import run_analysis
from services.run.checkpoint import Cancelled
from services.run.documents.compile import DocumentSpec
from services.run.evaluators import Evaluator
from services.run.experiment import ExperimentSpec
from services.run.patience import FIRST_DELAY, MAX_DELAY, ServiceHealth, Stopping, patiently
from services.run.pipeline import GenerationRecord, StageOutcome, run_experiment
from services.run.sql_store import RepositoryCheckpoint
from services.settings import Settings
from storage.records import CANCELLED, FAILED, QUEUED, RUNNING, SUCCEEDED, AnalysisRecord, LeaseLost, RunRecord
from storage.repository import Repository
from worker.errors import SwarmEvoError

log = logging.getLogger("swarmevo.coordinator")


def spec_of(run: RunRecord):
    """The run's ExperimentSpec, or DocumentSpec for a run submitted as an experiment document."""
    s = run.spec
    if isinstance(s.get("document"), dict):
        return DocumentSpec.make(s["document"], s["preset"], int(s["seed"]), s.get("overrides") or {})
    return ExperimentSpec.make(s["experiment"], s["fitness"], s["preset"], int(s["seed"]), s.get("overrides") or {})


class Coordinator:
    def __init__(
        self,
        repo: Repository,
        evaluator: Evaluator,
        owner: str | None = None,
        lease_seconds: float = 30.0,
        poll_seconds: float = 1.0,
        max_runs: int = 2,
        artefact_dir=None,
        stage_cache: bool = True,
        settings: Settings | None = None,
        on_generation: Callable[[GenerationRecord], None] | None = None,
        on_stage: Callable[[StageOutcome], None] | None = None,
    ) -> None:
        self.settings = settings
        """What ``build_coordinator`` made this coordinator from (the database it names, for its log line)."""
        self.on_generation, self.on_stage = on_generation, on_stage
        """Told of every generation and stage it commits (``swarmevo evolve``'s progress bar and files)."""
        self.repo = repo
        self.stage_cache = stage_cache
        """Take a stage another run has evolved with the same key from the store (services/run/stage_cache.py)."""
        self.artefact_dir = artefact_dir
        self.evaluator = evaluator
        self.owner = owner or f"{socket.gethostname()}:{os.getpid()}:{uuid.uuid4().hex[:8]}"
        self.lease_seconds = lease_seconds
        self.poll_seconds = poll_seconds
        self.max_runs = max_runs
        self._threads: dict[str, threading.Thread] = {}
        self.stop = threading.Event()
        self.health = ServiceHealth()
        """What the coordinator cannot do now (a busy or full database): /health and submissions say it."""

    def _patiently(self, call, where: str):
        return patiently(call, self.health, where, self.stop)

    # ------------------------------------------------------------------------------------------------
    def serve(self, exit_when_idle: bool = False, on_idle: Callable[[], None] | None = None) -> None:
        """Claim and run until stopped; with ``exit_when_idle``, until no run is queued or running anywhere
        (a run another coordinator held when it died is waited for until its lease expires, then taken).
        The loop never dies of an error: it logs it, names it in ``health``, waits and goes on."""
        delay = FIRST_DELAY
        while not self.stop.is_set():
            try:
                if self._serve_once(exit_when_idle, on_idle):
                    return
                self.health.recovered("loop")
                delay = FIRST_DELAY
            except Stopping:
                return
            except Exception as exc:
                log.exception("the coordinator's loop failed; going on in %.1f s", delay)
                self.health.failing("loop", f"{type(exc).__name__}: {exc}")
                self.stop.wait(delay)
                delay = min(2 * delay, MAX_DELAY)

    def _serve_once(self, exit_when_idle: bool, on_idle) -> bool:
        """One claim (or one wait); True when an idle coordinator may exit."""
        self._threads = {k: t for k, t in self._threads.items() if t.is_alive()}
        claimed = None
        if len(self._threads) < self.max_runs:
            claimed = self._patiently(lambda: self.repo.claim_run(self.owner, self.lease_seconds), "claim")
        if claimed is not None and claimed.id in self._threads:
            # our own run, whose lease ran out while the database was busy or full: the claim renewed it
            return False
        if claimed is not None:
            t = threading.Thread(target=self.execute, args=(claimed,), name=f"run-{claimed.id[:8]}", daemon=True)
            self._threads[claimed.id] = t
            t.start()
            return False
        if len(self._threads) < self.max_runs:  # an analysis is bounded work too: it takes a run's slot
            analysis = self._patiently(lambda: self.repo.claim_analysis(self.owner, self.lease_seconds), "claim")
            if analysis is not None and analysis.id not in self._threads:
                t = threading.Thread(
                    target=self.execute_analysis, args=(analysis,), name=f"analysis-{analysis.id[:8]}", daemon=True
                )
                self._threads[analysis.id] = t
                t.start()
                return False
        if exit_when_idle and not self._threads and not self._pending():
            return True
        if on_idle:
            on_idle()
        self.stop.wait(self.poll_seconds)
        return False

    def _pending(self) -> bool:
        return any(
            self._patiently(lambda s=s: self.repo.list_runs(status=s, limit=1)[1], "claim")
            or self._patiently(lambda s=s: self.repo.list_analyses(status=s, limit=1)[1], "claim")
            for s in (QUEUED, RUNNING)
        )

    def join(self, timeout: float | None = None) -> None:
        for t in list(self._threads.values()):
            t.join(timeout)

    # ------------------------------------------------------------------------------------------------
    def execute(self, run: RunRecord) -> None:
        lease_lost = threading.Event()
        done = threading.Event()
        beat = threading.Thread(target=self._heartbeat, args=(run.id, lease_lost, done), daemon=True)
        beat.start()
        try:
            spec = spec_of(run)
            checkpoint = RepositoryCheckpoint(
                self.repo,
                run.id,
                self.owner,
                spec,
                lease_lost,
                self.artefact_dir,
                self.health,
                self.stop,
                stage_cache=self.stage_cache,
            )
            run_experiment(
                spec,
                self.evaluator,
                run_id=run.id,
                checkpoint=checkpoint,
                on_generation=self.on_generation,
                on_stage=self.on_stage,
            )
            self._patiently(lambda: self.repo.finish_run(run.id, self.owner, SUCCEEDED), f"run {run.id[:8]}")
            log.info("run %s succeeded", run.id)
        except Stopping as exc:
            log.info("run %s stays RUNNING for the next coordinator: %s", run.id, exc)
        except Cancelled:
            self._finish(run.id, CANCELLED, "cancelled by request")
        except LeaseLost:
            log.warning("run %s: lease lost; another coordinator owns it now", run.id)
        except SwarmEvoError as exc:
            self._finish(run.id, FAILED, f"invalid run: {exc}")
        except Exception as exc:  # a run that cannot go on is marked FAILED with the reason
            if self._stopping():
                log.info("run %s stays RUNNING for the next coordinator: stopped by %r", run.id, exc)
                return
            log.exception("run %s failed", run.id)
            self._finish(run.id, FAILED, f"{type(exc).__name__}: {exc}")
        finally:
            done.set()
            beat.join()

    def _stopping(self) -> bool:
        """Asked to stop, or the process is exiting (its main thread has ended: a Ctrl-C, a SIGTERM): an error
        raised then comes from the stopping (a thread pool or Ray already shut down), not from the run, which
        must stay resumable rather than be marked FAILED."""
        return self.stop.is_set() or not threading.main_thread().is_alive()

    def execute_analysis(self, analysis: AnalysisRecord) -> None:
        try:
            done = run_analysis(self.repo, analysis.id, self.owner, self.evaluator, self.lease_seconds, halt=self.stop)
            log.info("analysis %s: %s", analysis.id, done.status)
        except Exception:  # run_analysis has marked it FAILED with the reason
            log.exception("analysis %s failed", analysis.id)

    def _finish(self, run_id: str, status: str, reason: str) -> None:
        try:
            self._patiently(lambda: self.repo.finish_run(run_id, self.owner, status, reason), f"run {run_id[:8]}")
        except (LeaseLost, Stopping):
            pass

    def _heartbeat(self, run_id: str, lease_lost: threading.Event, done: threading.Event) -> None:
        try:
            self._beat(run_id, lease_lost, done)
        finally:  # a run that ended between two failed beats must not leave its problem behind
            self.health.recovered(f"heartbeat of run {run_id[:8]}")

    def _beat(self, run_id: str, lease_lost: threading.Event, done: threading.Event) -> None:
        interval = self.lease_seconds / 3
        while not done.wait(interval):
            try:
                ok = self.repo.renew_lease(run_id, self.owner, self.lease_seconds)
            except Exception as exc:  # a busy database: try again on the next beat; the lease stays ours
                log.warning("heartbeat of run %s failed: %s", run_id, exc)
                self.health.failing(f"heartbeat of run {run_id[:8]}", str(exc))
                continue
            self.health.recovered(f"heartbeat of run {run_id[:8]}")
            if not ok:
                lease_lost.set()
                return
