"""The coordinator's Checkpoint: a run's progress written through the storage repository under its lease."""

from __future__ import annotations

import logging
import math
import os
import threading
from pathlib import Path

from services import es
from services.run.checkpoint import (
    Cancelled,
    artefact_from,
    episodes_to_json,
    result_from_row,
    state_from_row,
    state_to_row,
)
from services.run.experiment import ExperimentSpec
from services.run.patience import ServiceHealth, Stopping, patiently
from services.run.pipeline import GenerationRecord, StageOutcome
from storage.codecs import artefact_sha256, genome_bytes
from storage.records import LeaseLost
from storage.repository import CandidateResultRow, NewChampion, Repository

_RECORD_FIELDS = set(GenerationRecord.__dataclass_fields__)
log = logging.getLogger("swarmevo.coordinator")


def _record(metrics: dict) -> GenerationRecord:
    return GenerationRecord(**{k: v for k, v in metrics.items() if k in _RECORD_FIELDS})


def _clean(x: float) -> float | None:
    return x if x is not None and math.isfinite(x) else None


class RepositoryCheckpoint:
    """Every call waits out a busy or full database (``services/run/patience.py``) until ``stop`` is set."""

    def __init__(
        self,
        repo: Repository,
        run_id: str,
        owner: str,
        spec: ExperimentSpec,
        lease_lost: threading.Event | None = None,
        artefact_dir: Path | None = None,
        health: ServiceHealth | None = None,
        stop: threading.Event | None = None,
        stage_cache: bool = True,
    ) -> None:
        self.stage_cache = stage_cache
        self.stop = stop or threading.Event()
        self.repo = _Patient(repo, health or ServiceHealth(), f"run {run_id[:8]}", self.stop)
        self.artefact_dir = artefact_dir
        self.run_id = run_id
        self.owner = owner
        self.spec = spec
        self.lease_lost = lease_lost or threading.Event()
        self.plans = {p.stage: p for p in spec.stages()}
        self._lock = threading.Lock()  # decomposition and transportation commit from two threads

    def check(self) -> None:
        # between candidates: a stopped coordinator leaves the run RUNNING at once, not after its stage
        if self.stop.is_set():
            raise Stopping(f"run {self.run_id}: the coordinator stops")
        if self.lease_lost.is_set():
            raise LeaseLost(f"run {self.run_id}: lease lost")
        if self.repo.get_run(self.run_id).cancel_requested:
            raise Cancelled(f"run {self.run_id} was cancelled")

    def _history(self, stage: str) -> list[GenerationRecord]:
        return [_record(g.metrics) for g in self.repo.generations(self.run_id, limit=1_000_000) if g.stage == stage]

    def completed(self, stage):
        champ = self.repo.champion_of(self.run_id, stage)
        if champ is None:
            return None
        return StageOutcome(
            stage, artefact_from(self.repo.artefact(champ.artefact_sha256)), champ.heldout, tuple(self._history(stage))
        )

    def cached(self, stage, key):
        if not self.stage_cache:
            return None
        source = self.repo.cached_stage(key, self.run_id)
        if source is None:
            return None
        with self._lock:  # the run's progress counters: a sibling stage's commit must not overwrite them
            adopted = self.repo.adopt_stage(
                self.run_id, self.owner, stage, key, source, self.plans[stage].world_steps()
            )
        if not adopted:  # begun here already, or adopted by a retried call that did commit
            return self.completed(stage)
        log.info("run %s: %s taken from the stage cache (evolved by run %s)", self.run_id, stage, source)
        outcome = self.completed(stage)
        self._keep_copy(stage, outcome.champion.to_json())
        return outcome

    def begin(self, stage, key):
        self.repo.mark_stage(self.run_id, self.owner, stage, key)

    def resume(self, stage, params: es.ESParams):
        last = self.repo.last_generation(self.run_id, stage)
        if last is None:
            return None
        return last.index + 1, state_from_row(last.state, params, self.plans[stage].strategy), self._history(stage)

    def offspring(self, stage, generation, offspring):
        rows = [(i, genome_bytes(g), float(s)) for i, (g, s) in enumerate(zip(offspring.genomes, offspring.sigmas))]
        self.repo.save_candidates(self.run_id, self.owner, stage, generation, rows)

    def known_results(self, stage, generation):
        out = {}
        for c in self.repo.candidates(self.run_id, stage, generation):
            if c.attempts > 0:
                out[c.index] = (result_from_row(c.fitness, c.episodes, c.error), c.attempts)
        return out

    def results(self, stage, generation, results):
        rows = [
            CandidateResultRow(i, _clean(r.fitness), episodes_to_json(r), attempts, r.error)
            for i, (r, attempts) in results.items()
        ]
        self.repo.record_results(self.run_id, self.owner, stage, generation, rows)

    def commit(self, stage, generation, state, record: GenerationRecord, outcome: StageOutcome | None = None):
        plan = self.plans[stage]
        champion = None
        if outcome is not None:
            doc = outcome.champion.to_json()
            champion = NewChampion(
                stage,
                self.spec.experiment,
                plan.fitness,
                self.spec.top_fitness,
                float(outcome.heldout["fitness"]),
                outcome.heldout,
                artefact_sha256(doc),
                doc,
            )
        metrics = {k: (_clean(v) if isinstance(v, float) else v) for k, v in record.as_dict().items()}
        with self._lock:
            run = self.repo.get_run(self.run_id)
            progress = {
                "generations_done": run.generations_done + 1,
                "evaluations_done": run.evaluations_done + record.evaluations,
                "world_steps_done": run.world_steps_done
                + plan.generation_steps()
                + (plan.heldout_steps() if outcome is not None else 0),
                "best_fitness": _clean(record.best),
                "mean_fitness": _clean(record.mean),
                "evals_per_second": _clean(record.evals_per_second),
            }
            self.repo.commit_generation(
                self.run_id,
                self.owner,
                stage,
                generation,
                state_to_row(plan.strategy, state),
                metrics,
                progress,
                champion,
            )
        if champion is not None:
            self._keep_copy(stage, champion.artefact_document)

    def _keep_copy(self, stage: str, document: str) -> None:
        if self.artefact_dir is None:
            return
        try:  # a full disk is waited out; any other trouble with the copy leaves the run as it is
            self.repo.wait(lambda: self._copy_artefact(stage, document))
        except OSError as exc:
            log.warning("run %s: the champion of %s stays in the database only: %s", self.run_id, stage, exc)

    def _copy_artefact(self, stage: str, document: str) -> None:
        """A copy beside the database, for tools that read files; the database stays the source."""
        folder = self.artefact_dir / self.run_id
        folder.mkdir(parents=True, exist_ok=True)
        tmp = folder / f".{stage}.json.tmp"
        try:
            tmp.write_text(document, encoding="utf-8")
            os.replace(tmp, folder / f"{stage}.json")
        finally:
            tmp.unlink(missing_ok=True)


class _Patient:
    """The repository, each of its calls made ``patiently``."""

    def __init__(self, repo: Repository, health: ServiceHealth, where: str, stop: threading.Event) -> None:
        self._repo, self._health, self._where, self._stop = repo, health, where, stop

    def wait(self, call):
        return patiently(call, self._health, self._where, self._stop)

    def __getattr__(self, name):
        method = getattr(self._repo, name)
        return lambda *a, **k: self.wait(lambda: method(*a, **k))
