"""Records → public bodies. Kept out of the routes so that they stay thin."""

from __future__ import annotations

import math
from datetime import UTC, datetime
from typing import overload

from api.schemas import AnalysisPublic, ChampionPublic, GenerationPublic, RunPublic
from services.analysis.summary import varied
from storage.records import AnalysisRecord, ChampionRecord, GenerationMetrics, RunRecord, RunStatus
from storage.repository import utcnow


@overload
def _utc(t: datetime) -> datetime: ...
@overload
def _utc(t: None) -> None: ...
def _utc(t: datetime | None) -> datetime | None:
    """Stored times are naive UTC; the api says so (RFC 3339 with an offset)."""
    return t.replace(tzinfo=UTC) if t is not None else None


def _finite(x):
    return x if isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) else None


# What a database holds may predate the checks on what is stored (an imported file's provenance once went in
# unchecked): a field of the wrong type is shown as empty, so that no stored row can make a route fail.
def _text(x) -> str:
    return x if isinstance(x, str) else ""


def _int(x) -> int:
    return x if isinstance(x, int) and not isinstance(x, bool) else -1


def _object(x) -> dict | None:
    return x if isinstance(x, dict) else None


def run_public(r: RunRecord, cached_stages: dict[str, str] | None = None) -> RunPublic:
    now = utcnow()
    eta = None
    if r.status == RunStatus.RUNNING and r.started_at and r.world_steps_done > 0:
        elapsed = (now - r.started_at).total_seconds()
        eta = elapsed * (r.world_steps_total - r.world_steps_done) / r.world_steps_done
    elif r.status in (RunStatus.SUCCEEDED, RunStatus.FAILED, RunStatus.CANCELLED):
        eta = 0.0
    rate = None
    if r.started_at and r.world_steps_done > 0:
        end = now if r.status == RunStatus.RUNNING else r.updated_at
        seconds = (end - r.started_at).total_seconds()
        rate = r.world_steps_done / seconds if seconds > 0 else None
    s = r.spec if isinstance(r.spec, dict) else {}
    return RunPublic(
        id=r.id,
        name=_text(r.name),
        experiment=_text(s.get("experiment")),
        fitness=_text(s.get("fitness")),
        preset=_text(s.get("preset")),
        seed=_int(s.get("seed")),
        overrides=_object(s.get("overrides")) or {},
        status=r.status,
        reason=r.reason,
        cancel_requested=r.cancel_requested,
        stage=r.stage,
        generation=r.generations_done,
        generations_total=r.generations_total,
        evaluations_done=r.evaluations_done,
        best_fitness=_finite(r.best_fitness),
        mean_fitness=_finite(r.mean_fitness),
        evals_per_second=_finite(r.evals_per_second),
        world_steps_done=r.world_steps_done,
        world_steps_total=r.world_steps_total,
        eta_seconds=eta,
        world_steps_per_second=rate,
        reference=_object(s.get("reference")),
        cached_stages=cached_stages,
        document=_object(s.get("document")) if cached_stages is not None else None,
        document_sha256=s.get("document_sha256") if isinstance(s.get("document_sha256"), str) else None,
        lease_owner=r.lease_owner,
        lease_fresh=(r.lease_expires_at > now) if r.lease_expires_at else None,
        heartbeat_age_seconds=(now - r.heartbeat_at).total_seconds() if r.heartbeat_at else None,
        created_at=_utc(r.created_at),
        updated_at=_utc(r.updated_at),
    )


def generation_public(g: GenerationMetrics) -> GenerationPublic:
    m = g.metrics
    return GenerationPublic(
        seq=g.seq,
        stage=g.stage,
        index=g.index,
        best=_finite(m.get("best")),
        mean=_finite(m.get("mean")),
        median=_finite(m.get("median")),
        worst=_finite(m.get("worst")),
        best_so_far=_finite(m.get("best_so_far")),
        sigma_mean=_finite(m.get("sigma_mean")),
        evaluations=m.get("evaluations", 0),
        failed=m.get("failed", 0),
        seconds=m.get("seconds", 0.0),
        committed_at=_utc(g.committed_at),
    )


def champion_public(c: ChampionRecord) -> ChampionPublic:
    return ChampionPublic(
        id=c.id,
        run_id=c.run_id,
        stage=_text(c.stage),
        task=_text(c.stage),
        experiment=_text(c.experiment),
        fitness=_text(c.final_fitness),
        fitness_function=_text(c.fitness_function),
        heldout_fitness=_finite(c.heldout_fitness) or 0.0,
        heldout=_object(c.heldout) or {},
        artefact_url=f"/api/v1/champions/{c.id}/artefact",
        created_at=_utc(c.created_at),
        reference=_object(c.reference),
    )


def analysis_public(a: AnalysisRecord, prefix: str = "", with_summary: bool = True) -> AnalysisPublic:
    summary = _object(a.summary)
    plots = [f"{prefix}/analyses/{a.id}/plots/{d}.png" for d in varied(summary)] if summary else []
    return AnalysisPublic(
        id=a.id,
        name=_text(a.name),
        status=_text(a.status),
        reason=a.reason,
        created_at=_utc(a.created_at),
        started_at=_utc(a.started_at),
        cancel_requested=bool(a.cancel_requested),
        cells_done=_int(a.cells_done),
        cells_total=_int(a.cells_total),
        world_steps_done=_int(a.world_steps_done),
        world_steps_total=_int(a.world_steps_total),
        spec=_object(a.spec) or {},
        summary=summary if with_summary else None,
        plots=plots,
    )
