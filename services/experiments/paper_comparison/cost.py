"""What the paper preset would cost, from a comparison's own runs: each stage's core-seconds per world step
with the evolved controllers it trained (not the random controller of ``bench sim``), and the granularity
model's efficiency (services/run/granularity.py) for a cluster of 64 or 256 workers."""

from __future__ import annotations

import statistics

from services.experiments.paper_comparison.arms import ARMS
from services.run.coordinator import spec_of
from services.run.experiment import ExperimentSpec
from services.run.granularity import plan_tasks
from worker.names import PresetName, Stage
from worker.protocols import STAGES

CLUSTERS = (64, 256)
PAPER_TRIALS = 10
SIDE_BY_SIDE = (Stage.DECOMPOSITION, Stage.TRANSPORTATION)
"""Stages a composite run evolves at the same time on the same workers (services/run/pipeline.py)."""


def run_step_seconds(repo, run_id: str, workers: int) -> dict[str, float]:
    """Core-seconds per world step of each stage this run evolved itself (a stage from the stage cache was
    timed in its own run). A stage alone: its generations' seconds × workers over their world steps. The two
    stages that share the workers: the window from the first stage's last commit to their last commit ×
    workers, over both stages' world steps (training and held-out), the same figure for both."""
    plans = {p.stage: p for p in spec_of(repo.get_run(run_id)).stages()}
    cached = repo.stage_sources(run_id)
    rows = repo.generation_metrics(run_id, limit=1_000_000)
    out: dict[str, float] = {}
    for stage, plan in plans.items():
        if stage in cached or stage in SIDE_BY_SIDE:
            continue
        seconds = sum(float(g.metrics.get("seconds") or 0.0) for g in rows if g.stage == stage)
        generations = sum(1 for g in rows if g.stage == stage)
        if seconds > 0 and generations:
            out[stage] = seconds * workers / (generations * plan.generation_steps())
    pair = [s for s in SIDE_BY_SIDE if s in plans and s not in cached]
    before = [g.committed_at for g in rows if g.stage == Stage.EXPLORATION]
    ends = [g.committed_at for g in rows if g.stage in pair]
    if len(pair) == len(SIDE_BY_SIDE) and before and ends:
        window = (max(ends) - max(before)).total_seconds()
        steps = sum(
            sum(1 for g in rows if g.stage == s) * plans[s].generation_steps()
            + (plans[s].heldout_steps() if repo.champion_of(run_id, s) is not None else 0)
            for s in pair
        )
        if window > 0 and steps:
            for s in pair:
                out[s] = window * workers / steps
    return out


def step_seconds(repo, run_ids, workers: int) -> dict[str, dict]:
    """Per stage: the median over the runs of their core-seconds per world step, and each run's value."""
    per_stage: dict[str, list[float]] = {}
    for rid in run_ids:
        for stage, value in run_step_seconds(repo, rid, workers).items():
            per_stage.setdefault(stage, []).append(value)
    return {
        stage: {"median": statistics.median(per_stage[stage]), "runs": [round(x, 9) for x in per_stage[stage]]}
        for stage in STAGES
        if stage in per_stage
    }


def paper_cost(measured: dict[str, dict], fallback_seconds: float, clusters=CLUSTERS) -> list[dict]:
    """World steps, core-hours and wall hours on each cluster size, per arm of the paper preset (ten trials).
    A stage not timed here (an arm not run) takes ``fallback_seconds`` (``bench sim``) and says so. Each
    stage's wall time on W workers is its core time over W × the granularity model's predicted efficiency for
    the stage's λ, E and episode time; stages are summed one after another, which for the two side-by-side
    composite stages is an upper bound."""
    rows = []
    for experiment, fitness in ARMS:
        spec = ExperimentSpec.make(experiment, fitness, PresetName.PAPER, 0)
        steps = core_seconds = 0.0
        hours = {w: 0.0 for w in clusters}
        efficiency: dict[int, list[float]] = {w: [] for w in clusters}
        sources = []
        for plan in spec.stages():
            s = measured.get(plan.stage, {}).get("median")
            sources.append(plan.stage if s is not None else f"{plan.stage} (bench sim)")
            s = s if s is not None else fallback_seconds
            stage_steps = plan.world_steps() * PAPER_TRIALS
            steps += stage_steps
            core_seconds += stage_steps * s
            for w in clusters:
                eff = plan_tasks(plan.budget.lam, plan.budget.episodes, w, plan.steps * s).predicted_efficiency
                efficiency[w].append(round(eff, 3))
                hours[w] += stage_steps * s / (w * eff) / 3600
        rows.append(
            {
                "arm": f"{experiment}-{fitness}",
                "world_steps": steps,
                "core_hours": core_seconds / 3600,
                "timed_by": sources,
                **{f"hours_on_{w}": hours[w] for w in clusters},
                **{f"efficiency_{w}": efficiency[w] for w in clusters},
                "hours_on_cores": core_seconds / 3600 / clusters[0],
            }
        )
    return rows
