"""A run kept in a folder's own database (``swarmevo evolve --out DIR``): the same checkpoint and coordinator
as the service's, so a run that was interrupted, however, goes on from its last committed generation and
ends bit for bit where an uninterrupted one would."""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

from services.run.coordinator import Coordinator, spec_of
from services.run.evaluators import Evaluator
from services.run.experiment import ExperimentSpec
from services.run.pipeline import GenerationRecord, StageOutcome
from services.run.sql_store import RepositoryCheckpoint
from services.run.submit import submit
from storage.door import open_repository
from storage.records import SUCCEEDED, RunRecord
from storage.repository import Repository
from worker.errors import ConfigError, SwarmEvoError

RUN_DB = "run.db"
"""The folder's database; SQLite keeps its -wal and -shm files beside it."""
LEASE_SECONDS = 10.0
"""Short, so that a run left by a killed command is taken over a few seconds after ``--resume``."""
_FLOAT_FIELDS = {name for name, f in GenerationRecord.__dataclass_fields__.items() if f.type in (float, "float")}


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
        if (out / RUN_DB).exists():  # a second run beside it would make the folder two runs' at once
            raise ConfigError("--out", f"{out} already holds a run ({RUN_DB}); resume it, or replace it")
        out.mkdir(parents=True, exist_ok=True)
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
        runs = repo.list_runs(limit=2)[0]
        if len(runs) != 1:
            raise ConfigError("--resume", f"{out / RUN_DB} holds {len(runs)} runs, not the one a run folder holds")
        run = runs[0]
        if spec is not None and not same_run(run, spec):
            raise ConfigError(
                "--resume",
                f"{out} holds a run of {described(run.spec)}, not of {described(spec.as_dict())}; give its own "
                "settings (or none) to resume it, or --force to replace it",
            )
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
        """Runs it to the end (at once when it has ended) and returns every stage's outcome, as stored. A
        run whose last holder was killed is waited for until that holder's lease expires, then taken over."""
        coordinator = Coordinator(
            self.repo,
            evaluator,
            lease_seconds=LEASE_SECONDS,
            poll_seconds=0.5,
            max_runs=1,
            stage_cache=False,
            on_generation=on_generation,
            on_stage=on_stage,
        )
        try:
            coordinator.serve(exit_when_idle=True)
            coordinator.join()
        except KeyboardInterrupt:  # the run stops between two candidates and stays RUNNING, to be resumed
            coordinator.stop.set()
            coordinator.join()
            # its lease ends now, not in LEASE_SECONDS: a --resume right after takes it over at once
            self.repo.renew_lease(self.run.id, coordinator.owner, 0)
            raise
        self.run = self.repo.get_run(self.run.id)
        if self.run.status != SUCCEEDED:
            raise SwarmEvoError(f"the run in {self.out} ended {self.run.status}: {self.run.reason}")
        stored = RepositoryCheckpoint(self.repo, self.run.id, coordinator.owner, self.spec)
        return {p.stage: stored.completed(p.stage) for p in self.spec.stages()}
