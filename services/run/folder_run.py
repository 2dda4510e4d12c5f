"""A run kept in a folder's own database (``swarmevo evolve --out DIR``): the same checkpoint and coordinator
as the service's, so a run that was interrupted, however, goes on from its last committed generation and
ends bit for bit where an uninterrupted one would."""

from __future__ import annotations

import math
import os
import threading
import time
from collections.abc import Callable
from dataclasses import fields
from pathlib import Path
from typing import get_type_hints

from services.run.coordinator import Coordinator, spec_of
from services.run.evaluators import Evaluator
from services.run.experiment import ExperimentSpec
from services.run.patience import Stopping
from services.run.pipeline import GenerationRecord, StageOutcome
from services.run.sql_store import RepositoryCheckpoint
from services.run.submit import submit
from storage.door import open_repository
from storage.records import QUEUED, RUNNING, SUCCEEDED, RunRecord
from storage.repository import Repository
from worker.errors import ConfigError, SwarmEvoError

RUN_DB = "run.db"
"""The folder's database; SQLite keeps its -wal and -shm files beside it."""
LEASE_SECONDS = 10.0
"""Short, so that a run left by a killed command is taken over a few seconds after ``--resume``."""
INTERRUPT_POLL_S = 0.25
"""How soon a Ctrl-C that another thread took is seen by the main thread, which stops the run."""
_FLOAT_FIELDS = {f.name for f in fields(GenerationRecord) if get_type_hints(GenerationRecord)[f.name] is float}


def same_run(run: RunRecord, spec) -> bool:
    """Whether a stored run is this spec's: the same seed, world and stage plans (a built-in arm's run and
    its document's are the same run)."""
    try:
        theirs = spec_of(run)
    except SwarmEvoError:
        return False
    return (theirs.seed, theirs.world, theirs.stages()) == (spec.seed, spec.world, spec.stages())


def described(spec: dict) -> dict:
    """A run's spec for a message: its document by name, not in full."""
    if isinstance(spec.get("document"), dict):
        return {**{k: v for k, v in spec.items() if k != "document"}, "document": spec["document"].get("name")}
    return spec


def history_row(metrics: dict) -> dict:
    """A committed generation's metrics as ``evolve`` writes them (a NaN the database keeps as null is NaN)."""
    return {k: (math.nan if v is None and k in _FLOAT_FIELDS else v) for k, v in metrics.items()}


class FolderRun:
    """The one run of ``out``'s database: queued there by ``start``, found again by ``resume``."""

    def __init__(self, repo: Repository, run: RunRecord, out: Path) -> None:
        self.repo, self.run, self.out = repo, run, out
        self.spec = spec_of(run)

    @staticmethod
    def _open(out: Path) -> Repository:
        return open_repository(f"sqlite:///{out.resolve() / RUN_DB}", busy_timeout_ms=3000, upgrade_old=True)

    @classmethod
    def start(cls, spec: ExperimentSpec, out: Path) -> FolderRun:
        out.mkdir(parents=True, exist_ok=True)
        try:  # made here or refused: two commands started at once on one folder never share its database
            os.close(os.open(out / RUN_DB, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644))
        except FileExistsError:
            raise ConfigError("--out", f"{out} already holds a run ({RUN_DB}); resume it, or replace it") from None
        repo = cls._open(out)
        return cls(repo, submit(repo, spec, f"local-{spec.seed}"), out)

    @classmethod
    def resume(cls, out: Path, spec: ExperimentSpec | None = None) -> FolderRun:
        """The run in ``out``; ``spec``, when given, must be the run's own."""
        if not (out / RUN_DB).is_file():
            raise ConfigError(
                "--resume",
                f"{out} holds no run to resume (no {RUN_DB}); leave out --resume to start one there"
                + (", with --force if it holds files of another run" if out.is_dir() and any(out.iterdir()) else ""),
            )
        repo = cls._open(out)
        try:
            runs = repo.list_runs(limit=2)[0]
            if len(runs) != 1:  # 0: a command stopped between making the file and queueing its run
                raise ConfigError(
                    "--resume", f"{out / RUN_DB} holds {len(runs)} runs, not one; give --force to start over"
                )
            run = runs[0]
            if spec is not None and not same_run(run, spec):
                raise ConfigError(
                    "--resume",
                    f"{out} holds a run of {described(run.spec)}, not of {described(spec.as_dict())}; give its own "
                    "settings (or none) to resume it, or --force to replace it",
                )
        except BaseException:
            repo.close()
            raise
        return cls(repo, run, out)

    def close(self) -> None:
        """Closes the database, which folds its write-ahead log back in: the folder keeps one file."""
        self.repo.close()

    def history(self) -> list[dict]:
        """The committed generations, in the order they were committed."""
        return [history_row(g.metrics) for g in self.repo.generations(self.run.id, limit=1_000_000)]

    def execute(
        self,
        evaluator: Evaluator,
        on_generation: Callable[[GenerationRecord], None] | None = None,
        on_stage: Callable[[StageOutcome], None] | None = None,
    ) -> dict[str, StageOutcome]:
        """Runs it to the end (at once when it has ended) and returns every stage's outcome, as stored.

        The run is claimed here, not by a serving loop (which outlives any error): a run whose last holder
        was killed is taken over once that holder's lease has expired, one that another command holds is
        refused, and a storage error ends the command with its message. ``on_generation`` and ``on_stage``
        write the folder's files; when one of them fails (a full disk, a closed pipe) the run stops between
        two candidates and stays resumable, and their error is raised."""
        coordinator = Coordinator(self.repo, evaluator, lease_seconds=LEASE_SECONDS, max_runs=1, stage_cache=False)
        failed: list[BaseException] = []

        def guarded(write):
            if write is None:
                return None

            def call(x):
                try:
                    write(x)
                except Exception as exc:  # the folder's files, not the run: it must not be marked FAILED
                    failed.append(exc)
                    coordinator.stop.set()
                    raise Stopping(f"writing the folder's files failed: {exc}") from exc

            return call

        coordinator.on_generation, coordinator.on_stage = guarded(on_generation), guarded(on_stage)
        claimed = self._claim(coordinator.owner)
        if claimed is not None:
            # waited for by an event, not Thread.join: a Ctrl-C that lands in CPython 3.11's join marks a thread
            # that still runs as stopped (bpo-45274's fix), the next join returns at once, and the process
            # would exit mid-generation, its evolution threads failing the run as the interpreter shuts down.
            # With a time-out: a Ctrl-C taken by another thread only marks it pending, and a wait without one
            # would not see it until the run ended.
            ended = threading.Event()

            def execute() -> None:
                try:
                    coordinator.execute(claimed)
                finally:
                    ended.set()

            threading.Thread(target=execute, name="folder-run", daemon=True).start()
            try:
                while not ended.wait(INTERRUPT_POLL_S):
                    pass
            except KeyboardInterrupt:  # the run stops between two candidates and stays RUNNING, to be resumed
                coordinator.stop.set()
                _wait_through_interrupts(ended)
                self._hand_back(coordinator.owner)
                raise
        if failed:
            self._hand_back(coordinator.owner)
            raise failed[0]
        self.run = self.repo.get_run(self.run.id)
        if self.run.status != SUCCEEDED:
            raise SwarmEvoError(
                f"the run in {self.out} ended {self.run.status}: {self.run.reason}; --force starts it over"
            )
        stored = RepositoryCheckpoint(self.repo, self.run.id, coordinator.owner, self.spec)
        return {p.stage: stored.completed(p.stage) for p in self.spec.stages()}

    def _claim(self, owner: str) -> RunRecord | None:
        """The run, leased to ``owner``; None when it has ended already."""
        deadline = time.monotonic() + LEASE_SECONDS + 5
        while True:
            claimed = self.repo.claim_run(owner, LEASE_SECONDS)
            if claimed is not None:
                return claimed
            run = self.repo.get_run(self.run.id)
            if run.status not in (QUEUED, RUNNING):
                return None
            if time.monotonic() > deadline:
                raise SwarmEvoError(
                    f"the run in {self.out} is being run by {run.lease_owner} (another swarmevo evolve on this "
                    "folder?); wait for it, or stop it first"
                )
            time.sleep(0.5)

    def _hand_back(self, owner: str) -> None:
        """Its lease ends now, not in LEASE_SECONDS: a --resume right after takes it over at once."""
        self.repo.renew_lease(self.run.id, owner, 0)


def _wait_through_interrupts(ended: threading.Event) -> None:
    """Until ``ended``; another Ctrl-C meanwhile does not cut the wait short (stopping takes one candidate)."""
    while True:
        try:
            while not ended.wait(INTERRUPT_POLL_S):
                pass
            return
        except KeyboardInterrupt:
            continue
