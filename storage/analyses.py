"""The analyses' part of the storage contract (an analysis: stored champions over a grid of conditions), and
its SQL implementation, which SqlRepository takes in.

An analysis is leased like a run: the process working on it holds the lease, and every cell it records
checks the lease in the same transaction, so a process that lost it never writes beside the one that took
it over. A cell recorded twice (a retried commit) is kept as first written.
"""

from __future__ import annotations

import uuid
from collections.abc import Callable
from dataclasses import fields
from datetime import datetime, timedelta
from typing import Protocol

from sqlalchemy import Engine, func, or_, select, update

from storage import models as m
from storage.engine import read_session, write_session
from storage.records import CANCELLED, FAILED, FINAL, QUEUED, RUNNING, AnalysisCell, AnalysisRecord, LeaseLost, NotFound


class AnalysisStore(Protocol):
    def create_analysis(
        self, name: str, spec: dict, artefacts: dict[str, str], cells_total: int, world_steps_total: int
    ) -> AnalysisRecord:
        """A queued analysis, and the champions' artefact documents (by sha256) it needs, unless stored."""
        ...

    def get_analysis(self, analysis_id: str) -> AnalysisRecord: ...
    def list_analyses(
        self, status: str | None = None, limit: int = 50, offset: int = 0
    ) -> tuple[list[AnalysisRecord], int]: ...
    def claim_analysis(self, owner: str, lease_seconds: float, analysis_id: str | None = None) -> AnalysisRecord | None:
        """The oldest queued analysis, or one whose lease expired (only ``analysis_id`` if given), leased
        to ``owner``; None when there is none to take."""
        ...

    def renew_analysis_lease(self, analysis_id: str, owner: str, lease_seconds: float) -> bool: ...
    def request_analysis_cancel(self, analysis_id: str) -> AnalysisRecord: ...
    def requeue_analysis(self, analysis_id: str) -> AnalysisRecord:
        """A FAILED or CANCELLED analysis queued again, its recorded cells kept (a folder's rerun goes on)."""
        ...

    def record_analysis_cell(
        self,
        analysis_id: str,
        owner: str,
        champion: int,
        condition: str,
        episodes: list,
        seconds: float,
        world_steps: int,
    ) -> AnalysisCell:
        """One cell's episodes, and the progress they make, in one transaction under the lease."""
        ...

    def analysis_cells(self, analysis_id: str, after: int = -1) -> list[AnalysisCell]: ...
    def finish_analysis(
        self, analysis_id: str, owner: str, status: str, reason: str | None = None, summary: dict | None = None
    ) -> None: ...


def _analysis(a: m.Analysis) -> AnalysisRecord:
    values = {f.name: getattr(a, f.name) for f in fields(AnalysisRecord)}
    return AnalysisRecord(
        **{
            **values,
            "spec": dict(a.spec) if isinstance(a.spec, dict) else {},
            "cancel_requested": bool(a.cancel_requested),
            "summary": dict(a.summary) if isinstance(a.summary, dict) else None,
        }
    )


def _cell(c: m.AnalysisCell) -> AnalysisCell:
    return AnalysisCell(c.analysis_id, c.champion, c.condition, list(c.episodes), c.seconds, c.seq, c.committed_at)


class SqlAnalyses:
    """The analyses of SqlRepository (its ``engine`` and ``_now``)."""

    engine: Engine
    _now: Callable[[], datetime]

    def create_analysis(self, name, spec, artefacts, cells_total, world_steps_total):
        now = self._now()
        row = m.Analysis(
            id=str(uuid.uuid4()),
            name=name,
            spec=spec,
            status=QUEUED,
            created_at=now,
            updated_at=now,
            cancel_requested=False,
            cells_done=0,
            cells_total=cells_total,
            world_steps_done=0,
            world_steps_total=world_steps_total,
        )
        with write_session(self.engine) as s:
            for sha, document in artefacts.items():
                if s.get(m.Artefact, sha) is None:
                    s.add(m.Artefact(sha256=sha, document=document))
            s.add(row)
            s.flush()
            return _analysis(row)

    def get_analysis(self, analysis_id):
        with read_session(self.engine) as s:
            row = s.get(m.Analysis, analysis_id)
            if row is None:
                raise NotFound(f"analysis {analysis_id} not found")
            return _analysis(row)

    def list_analyses(self, status=None, limit=50, offset=0):
        q = select(m.Analysis)
        if status:
            q = q.where(m.Analysis.status == status)
        with read_session(self.engine) as s:
            count = s.scalar(select(func.count()).select_from(q.subquery()))
            rows = s.scalars(q.order_by(m.Analysis.created_at.desc(), m.Analysis.id).limit(limit).offset(offset)).all()
            return [_analysis(a) for a in rows], int(count)

    def claim_analysis(self, owner, lease_seconds, analysis_id=None):
        now = self._now()
        q = select(m.Analysis).where(
            or_(m.Analysis.status == QUEUED, (m.Analysis.status == RUNNING) & (m.Analysis.lease_expires_at < now))
        )
        if analysis_id is not None:
            q = q.where(m.Analysis.id == analysis_id)
        with write_session(self.engine) as s:
            row = s.scalars(
                q.order_by(m.Analysis.created_at, m.Analysis.id).limit(1).with_for_update(skip_locked=True)
            ).first()
            if row is None:
                return None
            row.status, row.started_at = RUNNING, row.started_at or now
            row.lease_owner, row.lease_expires_at = owner, now + timedelta(seconds=lease_seconds)
            row.updated_at = now
            s.flush()
            return _analysis(row)

    def renew_analysis_lease(self, analysis_id, owner, lease_seconds):
        now = self._now()
        with write_session(self.engine) as s:
            res = s.execute(
                update(m.Analysis)
                .where(m.Analysis.id == analysis_id, m.Analysis.lease_owner == owner, m.Analysis.status == RUNNING)
                .values(lease_expires_at=now + timedelta(seconds=lease_seconds))
            )
            return res.rowcount == 1

    def request_analysis_cancel(self, analysis_id):
        with write_session(self.engine) as s:
            row = s.get(m.Analysis, analysis_id, with_for_update=True)
            if row is None:
                raise NotFound(f"analysis {analysis_id} not found")
            if row.status == QUEUED:
                row.status, row.reason = CANCELLED, "cancelled before it started"
            elif row.status not in FINAL:
                row.cancel_requested = True
            row.updated_at = self._now()
            s.flush()
            return _analysis(row)

    def requeue_analysis(self, analysis_id):
        with write_session(self.engine) as s:
            row = s.get(m.Analysis, analysis_id, with_for_update=True)
            if row is None:
                raise NotFound(f"analysis {analysis_id} not found")
            if row.status in (FAILED, CANCELLED):
                row.status, row.reason, row.cancel_requested = QUEUED, None, False
                row.updated_at = self._now()
            s.flush()
            return _analysis(row)

    def _owned_analysis(self, s, analysis_id, owner) -> m.Analysis:
        row = s.get(m.Analysis, analysis_id, with_for_update=True)
        if row is None:
            raise NotFound(f"analysis {analysis_id} not found")
        if row.lease_owner != owner or row.status != RUNNING:
            raise LeaseLost(f"analysis {analysis_id} is not leased to {owner}")
        return row

    def record_analysis_cell(self, analysis_id, owner, champion, condition, episodes, seconds, world_steps):
        now = self._now()
        with write_session(self.engine) as s:
            row = self._owned_analysis(s, analysis_id, owner)
            existing = s.get(m.AnalysisCell, (analysis_id, champion, condition))
            if existing is not None:
                return _cell(existing)
            seq = (
                s.scalar(
                    select(func.coalesce(func.max(m.AnalysisCell.seq), -1)).where(
                        m.AnalysisCell.analysis_id == analysis_id
                    )
                )
                + 1
            )
            cell = m.AnalysisCell(
                analysis_id=analysis_id,
                champion=champion,
                condition=condition,
                episodes=episodes,
                seconds=seconds,
                seq=seq,
                committed_at=now,
            )
            s.add(cell)
            row.cells_done += 1
            row.world_steps_done += world_steps
            row.updated_at = now
            s.flush()
            return _cell(cell)

    def analysis_cells(self, analysis_id, after=-1):
        with read_session(self.engine) as s:
            rows = s.scalars(
                select(m.AnalysisCell)
                .where(m.AnalysisCell.analysis_id == analysis_id, m.AnalysisCell.seq > after)
                .order_by(m.AnalysisCell.seq)
            ).all()
            return [_cell(c) for c in rows]

    def finish_analysis(self, analysis_id, owner, status, reason=None, summary=None):
        with write_session(self.engine) as s:
            row = self._owned_analysis(s, analysis_id, owner)
            row.status, row.reason, row.summary = status, reason, summary
            row.lease_owner, row.lease_expires_at = None, None
            row.updated_at = self._now()
