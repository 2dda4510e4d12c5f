"""Frozen values the repository returns; never ORM rows (an ORM row outlives its session badly)."""

from __future__ import annotations

from dataclasses import dataclass
from datetime import datetime
from enum import StrEnum


class RunStatus(StrEnum):
    """A run's status, as stored and as every route, view and command shows it (storage imports nothing of
    the project, so this enum lives here rather than beside worker.names)."""

    QUEUED = "QUEUED"
    RUNNING = "RUNNING"
    SUCCEEDED = "SUCCEEDED"
    FAILED = "FAILED"
    CANCELLED = "CANCELLED"

    def __repr__(self) -> str:
        return repr(self.value)


QUEUED, RUNNING, SUCCEEDED, FAILED, CANCELLED = RunStatus
STATUSES = tuple(RunStatus)
FINAL = (SUCCEEDED, FAILED, CANCELLED)


@dataclass(frozen=True, kw_only=True)
class RunRecord:
    """Built by keyword only: a run has too many fields to pass them in order."""

    id: str
    name: str
    spec: dict
    """experiment, fitness, preset, seed, overrides."""
    status: str
    reason: str | None = None
    created_at: datetime
    updated_at: datetime
    started_at: datetime | None = None
    """When a coordinator first claimed it."""
    lease_owner: str | None = None
    lease_expires_at: datetime | None = None
    heartbeat_at: datetime | None = None
    cancel_requested: bool = False
    stage: str | None = None
    """The stage last committed (or being worked on)."""
    generations_done: int = 0
    generations_total: int
    evaluations_done: int = 0
    world_steps_done: int = 0
    world_steps_total: int
    best_fitness: float | None = None
    mean_fitness: float | None = None
    evals_per_second: float | None = None


@dataclass(frozen=True)
class GenerationRow:
    """One committed generation of one stage: the ES state after it, and its metrics."""

    run_id: str
    stage: str
    index: int
    seq: int
    """Commit order within the run (0, 1, …): what SSE and ?after= page by."""
    state: dict
    """ES state: ``strategy`` (its name) and ``document`` (bytes only the strategy reads)."""
    metrics: dict
    committed_at: datetime


@dataclass(frozen=True)
class GenerationMetrics:
    """A committed generation without its ES state: what progress views send (the state of a paper-sized
    run is hundreds of KB a row, its metrics a few hundred bytes)."""

    run_id: str
    stage: str
    index: int
    seq: int
    metrics: dict
    committed_at: datetime


@dataclass(frozen=True)
class CandidateRow:
    run_id: str
    stage: str
    generation: int
    index: int
    genome: bytes
    sigma: float
    fitness: float | None
    episodes: list | None
    attempts: int
    error: str | None


@dataclass(frozen=True)
class ChampionFields:
    """What a champion is, as the pipeline gives it (``NewChampion``) and the store gives it back
    (``ChampionRecord``)."""

    stage: str
    experiment: str
    fitness_function: str
    final_fitness: str
    """The run's F1/F2, so champions of sub-stages can be queried by the arm they belong to."""
    heldout_fitness: float
    heldout: dict
    artefact_sha256: str


@dataclass(frozen=True, kw_only=True)
class ChampionRecord(ChampionFields):
    """A stored champion: its fields, its id, its run and when it was stored."""

    id: int
    run_id: str
    created_at: datetime
    reference: dict | None = None
    """For an imported reference champion: where it comes from (its run's ``spec["reference"]``)."""


class StorageError(Exception):
    """Root of storage errors (storage imports nothing of the project, so it has its own root)."""


class NotFound(StorageError):
    pass


class LeaseLost(StorageError):
    """The run's lease is held by another coordinator (or expired and was taken): stop writing."""


class SchemaOutOfDate(StorageError):
    pass


class StorageUnavailable(StorageError):
    """The database cannot be used right now (locked by another process past the busy timeout, unreadable,
    or gone): nothing was changed, and the same call may work later."""


@dataclass(frozen=True, kw_only=True)
class AnalysisRecord:
    """An analysis (services/analysis): stored champions evaluated over a grid of conditions; bounded work
    with a lease, as a run."""

    id: str
    name: str
    spec: dict
    """The champions (by artefact sha256) and the grid, as services/analysis/spec.py writes them."""
    status: str
    reason: str | None = None
    created_at: datetime
    updated_at: datetime
    started_at: datetime | None = None
    lease_owner: str | None = None
    lease_expires_at: datetime | None = None
    cancel_requested: bool = False
    cells_done: int = 0
    cells_total: int
    """(champion, condition) pairs; a cell is one champion on all the layouts under one condition."""
    world_steps_done: int = 0
    world_steps_total: int
    summary: dict | None = None
    """The table, written when the analysis succeeds."""


@dataclass(frozen=True)
class AnalysisCell:
    """One champion's episodes under one condition, in layout order."""

    analysis_id: str
    champion: int
    """Its index in the spec's champions."""
    condition: str
    """The condition's key (services/analysis/grid.py)."""
    episodes: list
    seconds: float
    """Compute seconds the cell's episodes took on the workers."""
    seq: int
    """Commit order within the analysis (0, 1, …): what SSE pages by."""
    committed_at: datetime
