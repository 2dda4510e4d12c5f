"""An analysis of stored champions, as the service takes it: champions by id, the grid as data."""

from __future__ import annotations

from services.analysis.grid import Grid
from services.analysis.spec import ANALYSIS_SEED, AnalysisSpec, Champion
from storage.records import AnalysisRecord, NotFound
from worker.errors import ConfigError
from worker.names import SUBTASKS


def champion_label(record) -> str:
    """How a stored champion is named in an analysis's table: its arm (or stage) and id."""
    name = record.stage if record.stage in SUBTASKS else f"{record.experiment}-{record.final_fitness}"
    return f"{name}-{record.id}"


def spec_of_champions(
    repo, champion_ids: list[int], grid: dict, layouts: int, layout_seed: int | None, steps: int
) -> AnalysisSpec:
    if len(set(champion_ids)) != len(champion_ids):
        raise ConfigError("champions", f"names a champion twice: {champion_ids}")
    champions = []
    for i, cid in enumerate(champion_ids):
        try:
            record = repo.get_champion(cid)
        except NotFound:
            raise ConfigError(f"champions.{i}", f"champion {cid} not found") from None
        champions.append(Champion(champion_label(record), repo.artefact(record.artefact_sha256), cid))
    return AnalysisSpec(
        tuple(champions), Grid.from_dict(grid), layouts, ANALYSIS_SEED if layout_seed is None else layout_seed, steps
    )


def submit_analysis(repo, spec: AnalysisSpec, name: str | None = None) -> AnalysisRecord:
    """Stored as queued, once every object of every condition can be placed."""
    spec.check_placement()
    name = name or f"analysis of {', '.join(c.label for c in spec.champions)}"
    return repo.create_analysis(
        name[:200], spec.stored(), spec.artefact_documents(), len(spec.cells), spec.world_steps()
    )
