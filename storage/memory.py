"""An in-memory Repository with the same contract as SqlRepository (for tests and throwaway runs)."""

from __future__ import annotations

import copy
import threading
import uuid
from collections.abc import Callable
from dataclasses import fields, replace
from datetime import datetime, timedelta

from storage.memory_analyses import MemoryAnalyses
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
from storage.repository import MIXED, utcnow


class MemoryRepository(MemoryAnalyses):
    def __init__(self, clock: Callable[[], datetime] = utcnow) -> None:
        self._now = clock  # as SqlRepository's
        self._lock = threading.RLock()
        self._runs: dict[str, RunRecord] = {}
        self._order: list[str] = []
        self._candidates: dict[tuple, CandidateRow] = {}
        self._generations: dict[str, list[GenerationRow]] = {}
        self._champions: list[ChampionRecord] = []
        self._artefacts: dict[str, str] = {}
        self._stage_keys: dict[tuple[str, str], str] = {}
        self._cached_from: dict[tuple[str, str], str] = {}
        self._init_analyses()

    def close(self):
        pass

    def change_token(self):
        return None  # a test double: nothing of it is kept for later

    async def change_token_async(self):
        return None

    def create_run(self, name, spec, generations_total, world_steps_total):
        now = self._now()
        run = RunRecord(
            id=str(uuid.uuid4()),
            name=name,
            spec=copy.deepcopy(spec),
            status=QUEUED,
            created_at=now,
            updated_at=now,
            generations_total=generations_total,
            world_steps_total=world_steps_total,
        )
        with self._lock:
            self._runs[run.id] = run
            self._order.append(run.id)
        return run

    def get_run(self, run_id):
        with self._lock:
            if run_id not in self._runs:
                raise NotFound(f"run {run_id} not found")
            return self._runs[run_id]

    def list_runs(self, status=None, experiment=None, limit=50, offset=0):
        with self._lock:
            runs = [self._runs[i] for i in self._order]
        runs = [
            r
            for r in runs
            if (not status or r.status == status) and (not experiment or r.spec.get("experiment") == experiment)
        ]
        runs.sort(key=lambda r: r.created_at, reverse=True)
        return runs[offset : offset + limit], len(runs)

    def _set(self, run_id, **changes):
        self._runs[run_id] = replace(self._runs[run_id], updated_at=self._now(), **changes)
        return self._runs[run_id]

    def request_cancel(self, run_id):
        with self._lock:
            run = self.get_run(run_id)
            if run.status == QUEUED:
                return self._set(run_id, status=CANCELLED, reason="cancelled before it started")
            if run.status not in FINAL:
                return self._set(run_id, cancel_requested=True)
            return self._set(run_id)

    def claim_run(self, owner, lease_seconds):
        now = self._now()
        with self._lock:
            for run_id in sorted(self._order, key=lambda i: (self._runs[i].created_at, i)):
                r = self._runs[run_id]
                if r.status == QUEUED or (
                    r.status == RUNNING and r.lease_expires_at is not None and r.lease_expires_at < now
                ):
                    return self._set(
                        run_id,
                        status=RUNNING,
                        lease_owner=owner,
                        heartbeat_at=now,
                        started_at=r.started_at or now,
                        lease_expires_at=now + timedelta(seconds=lease_seconds),
                    )
        return None

    def renew_lease(self, run_id, owner, lease_seconds):
        with self._lock:
            r = self.get_run(run_id)
            if r.lease_owner != owner or r.status != RUNNING:
                return False
            now = self._now()
            self._set(run_id, lease_expires_at=now + timedelta(seconds=lease_seconds), heartbeat_at=now)
            return True

    def _owned(self, run_id, owner):
        r = self.get_run(run_id)
        if r.lease_owner != owner or r.status != RUNNING:
            raise LeaseLost(f"run {run_id} is not leased to {owner}")

    def finish_run(self, run_id, owner, status, reason=None):
        with self._lock:
            self._owned(run_id, owner)
            self._set(run_id, status=status, reason=reason, lease_owner=None, lease_expires_at=None)

    def save_candidates(self, run_id, owner, stage, generation, rows):
        with self._lock:
            self._owned(run_id, owner)
            for index, genome, sigma in rows:
                key = (run_id, stage, generation, index)
                if key not in self._candidates:
                    self._candidates[key] = CandidateRow(
                        run_id, stage, generation, index, bytes(genome), sigma, None, None, 0, None
                    )

    def candidates(self, run_id, stage, generation):
        with self._lock:
            rows = [c for k, c in self._candidates.items() if k[:3] == (run_id, stage, generation)]
        return sorted(rows, key=lambda c: c.index)

    def record_results(self, run_id, owner, stage, generation, results):
        with self._lock:
            self._owned(run_id, owner)
            for r in results:
                key = (run_id, stage, generation, r.index)
                if key not in self._candidates:
                    raise NotFound(f"candidate {r.index} of {stage} generation {generation} was never written")
                self._candidates[key] = replace(
                    self._candidates[key],
                    fitness=r.fitness,
                    episodes=copy.deepcopy(r.episodes),
                    attempts=r.attempts,
                    error=r.error,
                )

    def commit_generation(self, run_id, owner, stage, index, state, metrics, progress, champion=None):
        with self._lock:
            self._owned(run_id, owner)
            rows = self._generations.setdefault(run_id, [])
            for g in rows:
                if g.stage == stage and g.index == index:
                    return g
            g = GenerationRow(run_id, stage, index, len(rows), dict(state), copy.deepcopy(metrics), self._now())
            rows.append(g)
            self._set(run_id, stage=stage, **progress)
            if champion is not None:
                self._add_champion(run_id, champion, self._now())
            return g

    def last_generation(self, run_id, stage):
        with self._lock:
            rows = [g for g in self._generations.get(run_id, []) if g.stage == stage]
        return max(rows, key=lambda g: g.index) if rows else None

    def generations(self, run_id, after=-1, limit=1000):
        with self._lock:
            rows = [g for g in self._generations.get(run_id, []) if g.seq > after]
        return rows[:limit]

    def generation_metrics(self, run_id, after=-1, limit=1000):
        return [
            GenerationMetrics(g.run_id, g.stage, g.index, g.seq, dict(g.metrics), g.committed_at)
            for g in self.generations(run_id, after, limit)
        ]

    # --- the stage cache, as SqlRepository's ------------------------------------------------------
    def mark_stage(self, run_id, owner, stage, cache_key):
        with self._lock:
            self._owned(run_id, owner)
            known = self._stage_keys.get((run_id, stage))
            begun = any(g.stage == stage for g in self._generations.get(run_id, []))
            if known is None and not begun:
                self._stage_keys[(run_id, stage)] = cache_key
            elif known != cache_key:
                self._stage_keys[(run_id, stage)] = MIXED

    def cached_stage(self, cache_key, exclude_run):
        with self._lock:
            done = [
                c
                for c in self._champions
                if c.run_id != exclude_run and self._stage_keys.get((c.run_id, c.stage)) == cache_key
            ]
            done.sort(key=lambda c: ((c.run_id, c.stage) in self._cached_from, c.created_at, c.id))
            return done[0].run_id if done else None

    def adopt_stage(self, run_id, owner, stage, cache_key, source_run, world_steps):
        with self._lock:
            self._owned(run_id, owner)
            rows = self._generations.setdefault(run_id, [])
            source = next((c for c in self._champions if c.run_id == source_run and c.stage == stage), None)
            if any(g.stage == stage for g in rows) or source is None:
                return False
            copied = sorted(
                (g for g in self._generations.get(source_run, []) if g.stage == stage), key=lambda g: g.index
            )
            now = self._now()
            for g in copied:
                rows.append(
                    GenerationRow(run_id, stage, g.index, len(rows), dict(g.state), copy.deepcopy(g.metrics), now)
                )
            self._stage_keys[(run_id, stage)] = cache_key
            self._cached_from[(run_id, stage)] = source_run
            run = self._runs[run_id]
            self._champions.append(
                replace(
                    source,
                    id=len(self._champions) + 1,
                    run_id=run_id,
                    created_at=now,
                    experiment=run.spec.get("experiment", source.experiment),
                    final_fitness=run.spec.get("fitness", source.final_fitness),
                    heldout=copy.deepcopy(source.heldout),
                    reference=None,
                )
            )
            last = copied[-1].metrics if copied else {}
            self._set(
                run_id,
                stage=stage,
                generations_done=run.generations_done + len(copied),
                world_steps_total=max(run.world_steps_total - world_steps, run.world_steps_done),
                **({"best_fitness": last.get("best"), "mean_fitness": last.get("mean")} if copied else {}),
            )
            return True

    def stage_sources(self, run_id):
        with self._lock:
            return {stage: src for (rid, stage), src in self._cached_from.items() if rid == run_id}

    def _referenced(self, c: ChampionRecord) -> ChampionRecord:
        ref = self._runs[c.run_id].spec.get("reference")
        return replace(c, reference=copy.deepcopy(ref)) if ref else c

    def champion_of(self, run_id, stage):
        with self._lock:
            c = next((c for c in self._champions if c.run_id == run_id and c.stage == stage), None)
            return self._referenced(c) if c else None

    def import_champion(self, run_id, name, spec, champion):
        with self._lock:
            if run_id in self._runs:
                return self.champion_of(run_id, champion.stage), False
            now = self._now()
            self._runs[run_id] = RunRecord(
                id=run_id,
                name=name,
                spec=copy.deepcopy(spec),
                status=SUCCEEDED,
                created_at=now,
                updated_at=now,
                stage=champion.stage,
                generations_total=0,
                world_steps_total=0,
            )
            self._order.append(run_id)
            self._add_champion(run_id, champion, now)
            return self.champion_of(run_id, champion.stage), True

    def _add_champion(self, run_id, champion, now) -> None:
        """As SqlRepository's: the champion, and its artefact unless the same document is stored already."""
        self._artefacts.setdefault(champion.artefact_sha256, champion.artefact_document)
        kept = {f.name: getattr(champion, f.name) for f in fields(ChampionFields)}
        kept["heldout"] = copy.deepcopy(champion.heldout)  # the caller's dict is never the stored one
        self._champions.append(ChampionRecord(**kept, id=len(self._champions) + 1, run_id=run_id, created_at=now))

    def champions(self, experiment=None, final_fitness=None, stage=None, limit=50, offset=0, run_id=None):
        with self._lock:
            rows = [
                c
                for c in self._champions
                if (not run_id or c.run_id == run_id)
                and (not experiment or c.experiment == experiment)
                and (not final_fitness or c.final_fitness == final_fitness)
                and (not stage or c.stage == stage)
            ]
            rows.sort(key=lambda c: (-c.heldout_fitness, c.id))
            return [self._referenced(c) for c in rows[offset : offset + limit]], len(rows)

    def get_champion(self, champion_id):
        with self._lock:
            for c in self._champions:
                if c.id == champion_id:
                    return self._referenced(c)
        raise NotFound(f"champion {champion_id} not found")

    def artefact(self, sha256):
        with self._lock:
            if sha256 not in self._artefacts:
                raise NotFound(f"artefact {sha256} not found")
            return self._artefacts[sha256]
