"""The storage contract and its SQLite implementation.

One contract (``Repository``), two implementations: ``SqlRepository`` here and ``MemoryRepository``
(storage/memory.py); tests/storage/test_repository_contract.py runs the same tests against both.
Every write that a coordinator makes checks its lease in the same transaction, so a coordinator that lost
its run can never overwrite the work of the one that took it over.
"""

from __future__ import annotations

import uuid
from collections.abc import Callable
from dataclasses import dataclass, fields
from datetime import UTC, datetime, timedelta
from typing import Protocol

from sqlalchemy import func, or_, select, update
from sqlalchemy.engine import Engine

from storage import models as m
from storage.analyses import AnalysisStore, SqlAnalyses
from storage.engine import ChangeProbe, read_session, write_session
from storage.records import (
    CANCELLED,
    FINAL,
    QUEUED,
    RUNNING,
    SUCCEEDED,
    CandidateRow,
    ChampionFields,
    ChampionRecord,
    GenerationMetrics,
    GenerationRow,
    LeaseLost,
    NotFound,
    RunRecord,
)

MIXED = ""
"""The cache key of a stage begun under one key and resumed under another: it matches no key, so the stage
is never handed out."""


def utcnow() -> datetime:
    return datetime.now(UTC).replace(tzinfo=None)


@dataclass(frozen=True)
class NewChampion(ChampionFields):
    """A champion to store, with its artefact's document (stored once per sha256)."""

    artefact_document: str


@dataclass(frozen=True)
class CandidateResultRow:
    index: int
    fitness: float | None
    episodes: list | None
    attempts: int
    error: str | None


class Repository(AnalysisStore, Protocol):
    def create_run(self, name: str, spec: dict, generations_total: int, world_steps_total: int) -> RunRecord: ...
    def get_run(self, run_id: str) -> RunRecord: ...
    def list_runs(
        self, status: str | None = None, experiment: str | None = None, limit: int = 50, offset: int = 0
    ) -> tuple[list[RunRecord], int]: ...
    def request_cancel(self, run_id: str) -> RunRecord: ...
    def claim_run(self, owner: str, lease_seconds: float) -> RunRecord | None: ...
    def renew_lease(self, run_id: str, owner: str, lease_seconds: float) -> bool: ...
    def finish_run(self, run_id: str, owner: str, status: str, reason: str | None = None) -> None: ...
    def save_candidates(
        self, run_id: str, owner: str, stage: str, generation: int, rows: list[tuple[int, bytes, float]]
    ) -> None: ...
    def candidates(self, run_id: str, stage: str, generation: int) -> list[CandidateRow]: ...
    def record_results(
        self, run_id: str, owner: str, stage: str, generation: int, results: list[CandidateResultRow]
    ) -> None: ...
    def commit_generation(
        self,
        run_id: str,
        owner: str,
        stage: str,
        index: int,
        state: dict,
        metrics: dict,
        progress: dict,
        champion: NewChampion | None = None,
    ) -> GenerationRow: ...
    def last_generation(self, run_id: str, stage: str) -> GenerationRow | None: ...
    def generations(self, run_id: str, after: int = -1, limit: int = 1000) -> list[GenerationRow]: ...
    def generation_metrics(self, run_id: str, after: int = -1, limit: int = 1000) -> list[GenerationMetrics]: ...
    def champion_of(self, run_id: str, stage: str) -> ChampionRecord | None: ...
    def champions(
        self,
        experiment: str | None = None,
        final_fitness: str | None = None,
        stage: str | None = None,
        limit: int = 50,
        offset: int = 0,
        run_id: str | None = None,
    ) -> tuple[list[ChampionRecord], int]: ...
    def get_champion(self, champion_id: int) -> ChampionRecord: ...
    def artefact(self, sha256: str) -> str: ...
    def mark_stage(self, run_id: str, owner: str, stage: str, cache_key: str) -> None:
        """The cache key of a stage this run evolves, written as it starts (under the lease); a stage begun
        under another key, or before keys were kept, gets ``MIXED`` and is never handed out."""
        ...

    def cached_stage(self, cache_key: str, exclude_run: str) -> str | None:
        """The id of another run whose stage of this key is finished (the first finished; one evolved there
        before a copy), or None."""
        ...

    def adopt_stage(
        self, run_id: str, owner: str, stage: str, cache_key: str, source_run: str, world_steps: int
    ) -> bool:
        """The source run's generations and champion of ``stage``, copied into ``run_id`` as its own in one
        transaction (under the lease), with ``cached_from``. The run's progress counts the generations, and
        the stage's ``world_steps`` are taken off its total: they were spent by the source, so the run's
        world steps, rate and ETA stay those it computes itself. False, and nothing written, when ``run_id``
        has begun the stage already or the source has no champion of it."""
        ...

    def stage_sources(self, run_id: str) -> dict[str, str]:
        """Stage → the run it was copied from, for the stages of ``run_id`` that came from the cache."""
        ...

    def close(self) -> None:
        """Closes its connections (SQLite then folds its write-ahead log back into the file)."""
        ...

    def change_token(self) -> str | None:
        """A token that differs once anything has been committed since it was read (engine.ChangeProbe);
        None where there is none right now, and nothing may be kept for later."""
        ...

    async def change_token_async(self) -> str | None:
        """change_token, for an event loop: it never holds the loop up."""
        ...

    def import_champion(self, run_id: str, name: str, spec: dict, champion: NewChampion) -> tuple[ChampionRecord, bool]:
        """A champion made elsewhere, as the one champion of a finished run ``run_id`` whose ``spec`` says
        where it comes from (``spec["reference"]``). Idempotent: a run that exists is left as it is, and its
        champion returned with False."""
        ...


def _object(value) -> dict:
    """A stored JSON object as a dict; anything else (a row written before its fields were checked) as {}."""
    return dict(value) if isinstance(value, dict) else {}


def _reference(value) -> dict | None:
    """A run's ``spec.reference`` as read beside its champion: an object, or None for anything else."""
    return dict(value) if isinstance(value, dict) else None


def _run(r: m.Run) -> RunRecord:
    values = {f.name: getattr(r, f.name) for f in fields(RunRecord)}
    return RunRecord(**{**values, "spec": _object(r.spec), "cancel_requested": bool(r.cancel_requested)})


def _generation(g: m.Generation) -> GenerationRow:
    return GenerationRow(
        g.run_id,
        g.stage,
        g.index,
        g.seq,
        {"strategy": g.strategy, "document": g.state},
        dict(g.metrics),
        g.committed_at,
    )


def _candidate(c: m.Candidate) -> CandidateRow:
    return CandidateRow(
        c.run_id, c.stage, c.generation, c.index, c.genome, c.sigma, c.fitness, c.episodes, c.attempts, c.error
    )


def _champion(c: m.Champion, reference=None) -> ChampionRecord:
    return ChampionRecord(
        stage=c.stage,
        experiment=c.experiment,
        fitness_function=c.fitness_function,
        final_fitness=c.final_fitness,
        heldout_fitness=c.heldout_fitness,
        heldout=_object(c.heldout),
        artefact_sha256=c.artefact_sha256,
        id=c.id,
        run_id=c.run_id,
        created_at=c.created_at,
        reference=_reference(reference),
    )


def _with_reference(q):
    """A champion query with its run's ``spec.reference`` (read as JSON: an object, or None) beside each."""
    return q.add_columns(m.Run.spec["reference"]).join(m.Run, m.Run.id == m.Champion.run_id)


def _add_champion(s, run_id: str, champion: NewChampion, now: datetime) -> None:
    """The champion's row, and its artefact's unless the same document is stored already."""
    if s.get(m.Artefact, champion.artefact_sha256) is None:
        s.add(m.Artefact(sha256=champion.artefact_sha256, document=champion.artefact_document))
    s.add(
        m.Champion(
            run_id=run_id,
            stage=champion.stage,
            experiment=champion.experiment,
            fitness_function=champion.fitness_function,
            final_fitness=champion.final_fitness,
            heldout_fitness=champion.heldout_fitness,
            heldout=champion.heldout,
            artefact_sha256=champion.artefact_sha256,
            created_at=now,
        )
    )


class SqlRepository(SqlAnalyses):
    def __init__(self, engine: Engine, clock: Callable[[], datetime] = utcnow) -> None:
        self.engine = engine
        self._now = clock
        """Naive UTC now; the tests give a clock they advance, so that leases expire without sleeping."""
        self._probe = ChangeProbe(engine)

    def close(self):
        self._probe.close()
        self.engine.dispose()

    def change_token(self):
        return self._probe.token()

    async def change_token_async(self):
        return await self._probe.token_async()

    # --- runs ---------------------------------------------------------------------------------------
    def create_run(self, name, spec, generations_total, world_steps_total):
        now = self._now()
        row = m.Run(
            id=str(uuid.uuid4()),
            name=name,
            spec=spec,
            status=QUEUED,
            created_at=now,
            updated_at=now,
            cancel_requested=False,
            generations_done=0,
            generations_total=generations_total,
            evaluations_done=0,
            world_steps_done=0,
            world_steps_total=world_steps_total,
        )
        with write_session(self.engine) as s:
            s.add(row)
            s.flush()
            return _run(row)

    def get_run(self, run_id):
        with read_session(self.engine) as s:
            row = s.get(m.Run, run_id)
            if row is None:
                raise NotFound(f"run {run_id} not found")
            return _run(row)

    def list_runs(self, status=None, experiment=None, limit=50, offset=0):
        q = select(m.Run)
        if status:
            q = q.where(m.Run.status == status)
        if experiment:
            q = q.where(m.Run.spec["experiment"].as_string() == experiment)
        with read_session(self.engine) as s:
            count = s.scalar(select(func.count()).select_from(q.subquery()))
            rows = s.scalars(q.order_by(m.Run.created_at.desc(), m.Run.id).limit(limit).offset(offset)).all()
            return [_run(r) for r in rows], int(count)

    def request_cancel(self, run_id):
        with write_session(self.engine) as s:
            row = s.get(m.Run, run_id, with_for_update=True)  # PostgreSQL: not across a claim's commit
            if row is None:
                raise NotFound(f"run {run_id} not found")
            if row.status == QUEUED:
                row.status, row.reason = CANCELLED, "cancelled before it started"
            elif row.status not in FINAL:
                row.cancel_requested = True
            row.updated_at = self._now()
            s.flush()
            return _run(row)

    def claim_run(self, owner, lease_seconds):
        now = self._now()
        with write_session(self.engine) as s:
            row = s.scalars(
                select(m.Run)
                .where(or_(m.Run.status == QUEUED, (m.Run.status == RUNNING) & (m.Run.lease_expires_at < now)))
                .order_by(m.Run.created_at, m.Run.id)
                .limit(1)
                .with_for_update(skip_locked=True)
            ).first()  # PostgreSQL: two claims never take one run
            if row is None:
                return None
            row.status = RUNNING
            row.started_at = row.started_at or now
            row.lease_owner = owner
            row.lease_expires_at = now + timedelta(seconds=lease_seconds)
            row.heartbeat_at = now
            row.updated_at = now
            s.flush()
            return _run(row)

    def renew_lease(self, run_id, owner, lease_seconds):
        now = self._now()
        with write_session(self.engine) as s:
            res = s.execute(
                update(m.Run)
                .where(m.Run.id == run_id, m.Run.lease_owner == owner, m.Run.status == RUNNING)
                .values(lease_expires_at=now + timedelta(seconds=lease_seconds), heartbeat_at=now)
            )
            return res.rowcount == 1

    def _owned(self, s, run_id, owner) -> m.Run:
        row = s.get(m.Run, run_id, with_for_update=True)  # PostgreSQL: held until commit, against a claim
        if row is None:
            raise NotFound(f"run {run_id} not found")
        if row.lease_owner != owner or row.status != RUNNING:
            raise LeaseLost(f"run {run_id} is not leased to {owner}")
        return row

    def finish_run(self, run_id, owner, status, reason=None):
        with write_session(self.engine) as s:
            row = self._owned(s, run_id, owner)
            row.status, row.reason = status, reason
            row.lease_owner, row.lease_expires_at = None, None
            row.updated_at = self._now()

    # --- candidates and generations -----------------------------------------------------------------
    def save_candidates(self, run_id, owner, stage, generation, rows):
        with write_session(self.engine) as s:
            self._owned(s, run_id, owner)
            have = set(
                s.scalars(
                    select(m.Candidate.index).where(
                        m.Candidate.run_id == run_id, m.Candidate.stage == stage, m.Candidate.generation == generation
                    )
                )
            )
            for index, genome, sigma in rows:
                if index not in have:
                    s.add(
                        m.Candidate(
                            run_id=run_id,
                            stage=stage,
                            generation=generation,
                            index=index,
                            genome=genome,
                            sigma=sigma,
                            attempts=0,
                        )
                    )

    def candidates(self, run_id, stage, generation):
        with read_session(self.engine) as s:
            rows = s.scalars(
                select(m.Candidate)
                .where(m.Candidate.run_id == run_id, m.Candidate.stage == stage, m.Candidate.generation == generation)
                .order_by(m.Candidate.index)
            ).all()
            return [_candidate(c) for c in rows]

    def record_results(self, run_id, owner, stage, generation, results):
        with write_session(self.engine) as s:
            self._owned(s, run_id, owner)
            have = set(
                s.scalars(
                    select(m.Candidate.index).where(
                        m.Candidate.run_id == run_id, m.Candidate.stage == stage, m.Candidate.generation == generation
                    )
                )
            )
            for r in results:
                if r.index not in have:
                    raise NotFound(f"candidate {r.index} of {stage} generation {generation} was never written")
            if results:  # one UPDATE by primary key, executed for many rows (a get per row was 400 queries)
                s.execute(
                    update(m.Candidate),
                    [
                        {
                            "run_id": run_id,
                            "stage": stage,
                            "generation": generation,
                            "index": r.index,
                            "fitness": r.fitness,
                            "episodes": r.episodes,
                            "attempts": r.attempts,
                            "error": r.error,
                        }
                        for r in results
                    ],
                )

    def commit_generation(self, run_id, owner, stage, index, state, metrics, progress, champion=None):
        now = self._now()
        with write_session(self.engine) as s:
            run = self._owned(s, run_id, owner)
            existing = s.get(m.Generation, (run_id, stage, index))
            if existing is not None:  # already committed: a retried commit changes nothing
                return _generation(existing)
            seq = (
                s.scalar(select(func.coalesce(func.max(m.Generation.seq), -1)).where(m.Generation.run_id == run_id)) + 1
            )
            g = m.Generation(
                run_id=run_id,
                stage=stage,
                index=index,
                seq=seq,
                strategy=state["strategy"],
                state=state["document"],
                metrics=metrics,
                committed_at=now,
            )
            s.add(g)
            stage_row = s.get(m.Stage, (run_id, stage))
            if stage_row is None:
                stage_row = m.Stage(run_id=run_id, name=stage, status=RUNNING, generations_done=0)
                s.add(stage_row)
            stage_row.generations_done = index + 1
            for key, value in progress.items():
                setattr(run, key, value)
            run.stage = stage
            run.updated_at = now
            if champion is not None:
                stage_row.status = "DONE"
                _add_champion(s, run_id, champion, now)
            s.flush()
            return _generation(g)

    def last_generation(self, run_id, stage):
        with read_session(self.engine) as s:
            g = s.scalars(
                select(m.Generation)
                .where(m.Generation.run_id == run_id, m.Generation.stage == stage)
                .order_by(m.Generation.index.desc())
                .limit(1)
            ).first()
            return _generation(g) if g else None

    def generations(self, run_id, after=-1, limit=1000):
        with read_session(self.engine) as s:
            rows = s.scalars(
                select(m.Generation)
                .where(m.Generation.run_id == run_id, m.Generation.seq > after)
                .order_by(m.Generation.seq)
                .limit(limit)
            ).all()
            return [_generation(g) for g in rows]

    def generation_metrics(self, run_id, after=-1, limit=1000):
        # Only the columns a progress view sends: the ES state (parents, σ, best genome) stays on disk.
        g = m.Generation
        with read_session(self.engine) as s:
            rows = s.execute(
                select(g.run_id, g.stage, g.index, g.seq, g.metrics, g.committed_at)
                .where(g.run_id == run_id, g.seq > after)
                .order_by(g.seq)
                .limit(limit)
            ).all()
            return [GenerationMetrics(r.run_id, r.stage, r.index, r.seq, dict(r.metrics), r.committed_at) for r in rows]

    # --- the stage cache (services/run/stage_cache.py) ----------------------------------------------
    def mark_stage(self, run_id, owner, stage, cache_key):
        with write_session(self.engine) as s:
            self._owned(s, run_id, owner)
            row = s.get(m.Stage, (run_id, stage))
            if row is None:
                s.add(m.Stage(run_id=run_id, name=stage, status=RUNNING, generations_done=0, cache_key=cache_key))
            elif row.cache_key != cache_key:
                # begun under another key (other code), or before keys were kept: never handed out
                row.cache_key = MIXED if row.cache_key is not None or row.generations_done else cache_key

    def cached_stage(self, cache_key, exclude_run):
        q = (
            select(m.Stage.run_id)
            .join(m.Champion, (m.Champion.run_id == m.Stage.run_id) & (m.Champion.stage == m.Stage.name))
            .where(m.Stage.cache_key == cache_key, m.Stage.run_id != exclude_run)
            .order_by(m.Stage.cached_from.is_not(None), m.Champion.created_at, m.Champion.id)
            .limit(1)
        )
        with read_session(self.engine) as s:
            return s.scalar(q)

    def adopt_stage(self, run_id, owner, stage, cache_key, source_run, world_steps):
        now = self._now()
        with write_session(self.engine) as s:
            run = self._owned(s, run_id, owner)
            if s.scalar(
                select(func.count())
                .select_from(m.Generation)
                .where(m.Generation.run_id == run_id, m.Generation.stage == stage)
            ):
                return False
            source = s.scalars(
                select(m.Champion).where(m.Champion.run_id == source_run, m.Champion.stage == stage)
            ).first()
            if source is None:
                return False
            copied = s.scalars(
                select(m.Generation)
                .where(m.Generation.run_id == source_run, m.Generation.stage == stage)
                .order_by(m.Generation.index)
            ).all()
            seq = s.scalar(select(func.coalesce(func.max(m.Generation.seq), -1)).where(m.Generation.run_id == run_id))
            for g in copied:
                seq += 1
                s.add(
                    m.Generation(
                        run_id=run_id,
                        stage=stage,
                        index=g.index,
                        seq=seq,
                        strategy=g.strategy,
                        state=g.state,
                        metrics=dict(g.metrics),
                        committed_at=now,
                    )
                )
            row = s.get(m.Stage, (run_id, stage))
            if row is None:
                row = m.Stage(run_id=run_id, name=stage)
                s.add(row)
            row.status, row.generations_done, row.cache_key, row.cached_from = (
                "DONE",
                len(copied),
                cache_key,
                source_run,
            )
            spec = _object(run.spec)  # this run's experiment and final fitness, the source's stage
            s.add(
                m.Champion(
                    run_id=run_id,
                    stage=stage,
                    experiment=spec.get("experiment", source.experiment),
                    fitness_function=source.fitness_function,
                    final_fitness=spec.get("fitness", source.final_fitness),
                    heldout_fitness=source.heldout_fitness,
                    heldout=dict(source.heldout),
                    artefact_sha256=source.artefact_sha256,
                    created_at=now,
                )
            )
            run.generations_done += len(copied)
            run.world_steps_total = max(run.world_steps_total - world_steps, run.world_steps_done)
            run.stage, run.updated_at = stage, now
            if copied:
                last = copied[-1].metrics
                run.best_fitness, run.mean_fitness = last.get("best"), last.get("mean")
            return True

    def stage_sources(self, run_id):
        with read_session(self.engine) as s:
            rows = s.execute(
                select(m.Stage.name, m.Stage.cached_from).where(
                    m.Stage.run_id == run_id, m.Stage.cached_from.is_not(None)
                )
            ).all()
            return {name: source for name, source in rows}

    # --- champions ----------------------------------------------------------------------------------
    def champion_of(self, run_id, stage):
        with read_session(self.engine) as s:
            row = s.execute(
                _with_reference(select(m.Champion)).where(m.Champion.run_id == run_id, m.Champion.stage == stage)
            ).first()
            return _champion(*row) if row else None

    def champions(self, experiment=None, final_fitness=None, stage=None, limit=50, offset=0, run_id=None):
        q = select(m.Champion)
        if run_id:
            q = q.where(m.Champion.run_id == run_id)
        if experiment:
            q = q.where(m.Champion.experiment == experiment)
        if final_fitness:
            q = q.where(m.Champion.final_fitness == final_fitness)
        if stage:
            q = q.where(m.Champion.stage == stage)
        with read_session(self.engine) as s:
            count = s.scalar(select(func.count()).select_from(q.subquery()))
            rows = s.execute(
                _with_reference(q)
                .order_by(m.Champion.heldout_fitness.desc(), m.Champion.id)
                .limit(limit)
                .offset(offset)
            ).all()
            return [_champion(*r) for r in rows], int(count)

    def get_champion(self, champion_id):
        with read_session(self.engine) as s:
            row = s.execute(_with_reference(select(m.Champion)).where(m.Champion.id == champion_id)).first()
            if row is None:
                raise NotFound(f"champion {champion_id} not found")
            return _champion(*row)

    def import_champion(self, run_id, name, spec, champion):
        now = self._now()
        with write_session(self.engine) as s:
            if s.get(m.Run, run_id) is None:
                s.add(
                    m.Run(
                        id=run_id,
                        name=name,
                        spec=spec,
                        status=SUCCEEDED,
                        created_at=now,
                        updated_at=now,
                        cancel_requested=False,
                        stage=champion.stage,
                        generations_done=0,
                        generations_total=0,
                        evaluations_done=0,
                        world_steps_done=0,
                        world_steps_total=0,
                    )
                )
                _add_champion(s, run_id, champion, now)
                created = True
            else:
                created = False
        return self.champion_of(run_id, champion.stage), created

    def artefact(self, sha256):
        with read_session(self.engine) as s:
            a = s.get(m.Artefact, sha256)
            if a is None:
                raise NotFound(f"artefact {sha256} not found")
            return a.document
