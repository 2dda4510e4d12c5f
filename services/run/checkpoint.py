"""Where a stage's progress goes while it runs, so that a run can resume after a crash.

``run_stage`` reports to a Checkpoint: the offspring before they are dispatched, each result as it is
collected, and each generation (ES state, metrics, and on the last one the champion) in one commit.
``NullCheckpoint`` keeps nothing (``swarmevo evolve``); ``RepositoryCheckpoint`` writes through the storage
repository under the run's lease (the coordinator).
"""

from __future__ import annotations

import math
from typing import Protocol

from services import es
from services.es.document import StateDocumentError
from worker.controllers import artefact as artefacts
from worker.evaluate import CandidateResult
from worker.sim.metrics import EpisodeResult


class Cancelled(Exception):
    """The user asked to cancel the run."""


def state_to_row(strategy: str, state: es.ESState) -> dict:
    """What the repository stores of an ES state: the strategy's name and its document (opaque to storage)."""
    return {"strategy": strategy, "document": es.strategy(strategy).encode(state)}


def state_from_row(row: dict, params: es.ESParams, strategy: str) -> es.ESState:
    if row["strategy"] != strategy:
        raise StateDocumentError(
            f"this stage was evolved with strategy {row['strategy']!r}, but the run's "
            f"settings say {strategy!r}; resume it with strategy={row['strategy']}"
        )
    return es.strategy(strategy).decode(row["document"], params)


class Checkpoint(Protocol):
    def completed(self, stage: str):
        """The StageOutcome of a stage already finished, or None."""

    def cached(self, stage: str, key: str):
        """The StageOutcome of the same stage (same ``key``, services/run/stage_cache.py) finished by another
        run, now recorded as this run's; None when there is none, this run has begun the stage, or the
        cache is off."""

    def begin(self, stage: str, key: str) -> None:
        """The stage is evolved here, under ``key``: later runs may take it from the cache once it is done."""

    def resume(self, stage: str, params: es.ESParams):
        """(next generation, ES state, history so far) of a stage in progress, or None."""

    def offspring(self, stage: str, generation: int, offspring: es.Offspring) -> None: ...

    def known_results(self, stage: str, generation: int) -> dict[int, tuple[CandidateResult, int]]:
        """Results already collected (with their attempt counts), by offspring index."""

    def results(self, stage: str, generation: int, results: dict[int, tuple[CandidateResult, int]]) -> None: ...

    def commit(self, stage: str, generation: int, state: es.ESState, record, outcome=None) -> None: ...

    def check(self) -> None:
        """Raise Cancelled (or the storage's LeaseLost) when the run must stop."""


class NullCheckpoint:
    def completed(self, stage):
        return None

    def cached(self, stage, key):
        return None

    def begin(self, stage, key):
        pass

    def resume(self, stage, params):
        return None

    def offspring(self, stage, generation, offspring):
        pass

    def known_results(self, stage, generation):
        return {}

    def results(self, stage, generation, results):
        pass

    def commit(self, stage, generation, state, record, outcome=None):
        pass

    def check(self):
        pass


def episodes_to_json(result: CandidateResult) -> list:
    """Per-episode metrics, each with its fitness, as stored in the candidates table."""
    return [{**e.as_dict(), "fitness": f} for e, f in zip(result.episodes, result.episode_fitness)]


def result_from_row(fitness: float | None, episodes: list | None, error: str | None) -> CandidateResult:
    rows = [dict(e) for e in episodes or []]
    values = tuple(float(e.pop("fitness")) for e in rows)
    eps = tuple(EpisodeResult(**e) for e in rows)
    return CandidateResult(math.nan if fitness is None else float(fitness), values, eps, error)


def artefact_from(document: str):
    return artefacts.loads(document)
