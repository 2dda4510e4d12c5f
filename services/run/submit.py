"""Submitting runs: what the api and the tests call to queue an experiment."""

from __future__ import annotations

from services.run.experiment import ExperimentSpec
from storage.records import RunRecord
from storage.repository import Repository


def submit(repo: Repository, spec: ExperimentSpec, name: str | None = None) -> RunRecord:
    total_generations = sum(p.budget.generations for p in spec.stages())
    what = spec.document.name if hasattr(spec, "document") else f"{spec.experiment}-{spec.fitness}"
    label = name or f"{what}-{spec.preset}-seed{spec.seed}"
    return repo.create_run(label, spec.as_dict(), total_generations, spec.world_steps())
