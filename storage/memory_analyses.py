"""The analyses of MemoryRepository, with the contract of storage/analyses.py."""

from __future__ import annotations

import copy
import threading
import uuid
from collections.abc import Callable
from dataclasses import replace
from datetime import datetime, timedelta

from storage.records import CANCELLED, FAILED, FINAL, QUEUED, RUNNING, AnalysisCell, AnalysisRecord, LeaseLost, NotFound


class MemoryAnalyses:
    """Uses MemoryRepository's ``_lock``, ``_now`` and ``_artefacts``."""

    _lock: threading.RLock
    _now: Callable[[], datetime]
    _artefacts: dict[str, str]

    def _init_analyses(self) -> None:
        self._analyses: dict[str, AnalysisRecord] = {}
        self._cells: dict[str, list[AnalysisCell]] = {}

    def create_analysis(self, name, spec, artefacts, cells_total, world_steps_total):
        now = self._now()
        a = AnalysisRecord(
            id=str(uuid.uuid4()),
            name=name,
            spec=copy.deepcopy(spec),
            status=QUEUED,
            created_at=now,
            updated_at=now,
            cells_total=cells_total,
            world_steps_total=world_steps_total,
        )
        with self._lock:
            for sha, document in artefacts.items():
                self._artefacts.setdefault(sha, document)
            self._analyses[a.id], self._cells[a.id] = a, []
        return a

    def get_analysis(self, analysis_id):
        with self._lock:
            if analysis_id not in self._analyses:
                raise NotFound(f"analysis {analysis_id} not found")
            return self._analyses[analysis_id]

    def list_analyses(self, status=None, limit=50, offset=0):
        with self._lock:
            rows = [a for a in self._analyses.values() if not status or a.status == status]
        rows.sort(key=lambda a: (a.created_at, a.id), reverse=True)
        return rows[offset : offset + limit], len(rows)

    def _set_analysis(self, analysis_id, **changes) -> AnalysisRecord:
        self._analyses[analysis_id] = replace(self._analyses[analysis_id], updated_at=self._now(), **changes)
        return self._analyses[analysis_id]

    def claim_analysis(self, owner, lease_seconds, analysis_id=None):
        now = self._now()
        with self._lock:
            for a in sorted(self._analyses.values(), key=lambda a: (a.created_at, a.id)):
                if analysis_id is not None and a.id != analysis_id:
                    continue
                if a.status == QUEUED or (
                    a.status == RUNNING and a.lease_expires_at is not None and a.lease_expires_at < now
                ):
                    return self._set_analysis(
                        a.id,
                        status=RUNNING,
                        started_at=a.started_at or now,
                        lease_owner=owner,
                        lease_expires_at=now + timedelta(seconds=lease_seconds),
                    )
        return None

    def renew_analysis_lease(self, analysis_id, owner, lease_seconds):
        with self._lock:
            a = self._analyses.get(analysis_id)
            if a is None or a.lease_owner != owner or a.status != RUNNING:
                return False
            self._analyses[analysis_id] = replace(a, lease_expires_at=self._now() + timedelta(seconds=lease_seconds))
            return True

    def request_analysis_cancel(self, analysis_id):
        with self._lock:
            a = self.get_analysis(analysis_id)
            if a.status == QUEUED:
                return self._set_analysis(analysis_id, status=CANCELLED, reason="cancelled before it started")
            if a.status not in FINAL:
                return self._set_analysis(analysis_id, cancel_requested=True)
            return self._set_analysis(analysis_id)

    def requeue_analysis(self, analysis_id):
        with self._lock:
            a = self.get_analysis(analysis_id)
            if a.status in (FAILED, CANCELLED):
                return self._set_analysis(analysis_id, status=QUEUED, reason=None, cancel_requested=False)
            return a

    def _owned_analysis(self, analysis_id, owner) -> AnalysisRecord:
        a = self.get_analysis(analysis_id)
        if a.lease_owner != owner or a.status != RUNNING:
            raise LeaseLost(f"analysis {analysis_id} is not leased to {owner}")
        return a

    def record_analysis_cell(self, analysis_id, owner, champion, condition, episodes, seconds, world_steps):
        with self._lock:
            a = self._owned_analysis(analysis_id, owner)
            cells = self._cells[analysis_id]
            for c in cells:
                if (c.champion, c.condition) == (champion, condition):
                    return c
            cell = AnalysisCell(
                analysis_id, champion, condition, copy.deepcopy(episodes), seconds, len(cells), self._now()
            )
            cells.append(cell)
            self._set_analysis(
                analysis_id, cells_done=a.cells_done + 1, world_steps_done=a.world_steps_done + world_steps
            )
            return cell

    def analysis_cells(self, analysis_id, after=-1):
        with self._lock:
            self.get_analysis(analysis_id)
            return [c for c in self._cells[analysis_id] if c.seq > after]

    def finish_analysis(self, analysis_id, owner, status, reason=None, summary=None):
        with self._lock:
            self._owned_analysis(analysis_id, owner)
            self._set_analysis(
                analysis_id,
                status=status,
                reason=reason,
                summary=copy.deepcopy(summary),
                lease_owner=None,
                lease_expires_at=None,
            )
