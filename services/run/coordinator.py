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
from typing import Callable

from services.run.checkpoint import Cancelled
from services.run.evaluators import Evaluator
from services.run.experiment import ExperimentSpec
from services.run.pipeline import run_experiment
from services.run.sql_store import RepositoryCheckpoint
from storage.records import CANCELLED, FAILED, QUEUED, RUNNING, SUCCEEDED, LeaseLost, RunRecord
from storage.repository import Repository
from worker.errors import SwarmEvoError

log = logging.getLogger("swarmevo.coordinator")


def spec_of(run: RunRecord) -> ExperimentSpec:
    s = run.spec
    return ExperimentSpec.make(s["experiment"], s["fitness"], s["preset"], int(s["seed"]), s.get("overrides") or {})


class Coordinator:
    def __init__(self, repo: Repository, evaluator: Evaluator, owner: str | None = None, lease_seconds: float = 30.0,
                 poll_seconds: float = 1.0, max_runs: int = 2, artefact_dir=None) -> None:
        self.repo = repo
        self.artefact_dir = artefact_dir
        self.evaluator = evaluator
        self.owner = owner or f"{socket.gethostname()}:{os.getpid()}:{uuid.uuid4().hex[:8]}"
        self.lease_seconds = lease_seconds
        self.poll_seconds = poll_seconds
        self.max_runs = max_runs
        self._threads: dict[str, threading.Thread] = {}
        self.stop = threading.Event()

    # ------------------------------------------------------------------------------------------------
    def serve(self, exit_when_idle: bool = False, on_idle: Callable[[], None] | None = None) -> None:
        """Claim and run until stopped; with ``exit_when_idle``, until no run is queued or running anywhere
        (a run another coordinator held when it died is waited for until its lease expires, then taken)."""
        while not self.stop.is_set():
            self._threads = {k: t for k, t in self._threads.items() if t.is_alive()}
            claimed = None
            if len(self._threads) < self.max_runs:
                claimed = self.repo.claim_run(self.owner, self.lease_seconds)
            if claimed is not None:
                t = threading.Thread(target=self.execute, args=(claimed,), name=f"run-{claimed.id[:8]}", daemon=True)
                self._threads[claimed.id] = t
                t.start()
                continue
            if exit_when_idle and not self._threads and not self._pending():
                return
            if on_idle:
                on_idle()
            self.stop.wait(self.poll_seconds)

    def _pending(self) -> bool:
        return any(self.repo.list_runs(status=s, limit=1)[1] for s in (QUEUED, RUNNING))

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
            checkpoint = RepositoryCheckpoint(self.repo, run.id, self.owner, spec, lease_lost, self.artefact_dir)
            run_experiment(spec, self.evaluator, run_id=run.id, checkpoint=checkpoint)
            self.repo.finish_run(run.id, self.owner, SUCCEEDED)
            log.info("run %s succeeded", run.id)
        except Cancelled:
            self._finish(run.id, CANCELLED, "cancelled by request")
        except LeaseLost:
            log.warning("run %s: lease lost; another coordinator owns it now", run.id)
        except SwarmEvoError as exc:
            self._finish(run.id, FAILED, f"invalid run: {exc}")
        except Exception as exc:  # a run that cannot go on is marked FAILED with the reason
            log.exception("run %s failed", run.id)
            self._finish(run.id, FAILED, f"{type(exc).__name__}: {exc}")
        finally:
            done.set()
            beat.join()

    def _finish(self, run_id: str, status: str, reason: str) -> None:
        try:
            self.repo.finish_run(run_id, self.owner, status, reason)
        except LeaseLost:
            pass

    def _heartbeat(self, run_id: str, lease_lost: threading.Event, done: threading.Event) -> None:
        interval = self.lease_seconds / 3
        while not done.wait(interval):
            try:
                ok = self.repo.renew_lease(run_id, self.owner, self.lease_seconds)
            except Exception:  # a busy database: try again on the next beat, the lease has slack
                log.exception("heartbeat of run %s failed", run_id)
                continue
            if not ok:
                lease_lost.set()
                return

