"""Probe: what does the arbitrator learn over given leaves, under other settings of the allocation stage?

Takes a composite artefact's three leaves (by default those the committed probes ran on: trial 0 of the
small preset's v2 comparison at the preset, `docs/results/small/probes/leaves/composite-F2-trial0.json`,
which was the shipped composite-F2 champion then), evolves the allocation stage
again over them with the small preset's budget changed by ``--set`` (the names of ``--set`` in the
comparison: generations, lam, mu, episodes, strategy, ...), and evaluates the champion on the comparison's
20 report layouts, beside the same leaves under the rule allocation. It answers whether the arbitrator
stage, not the leaves, is what holds a composite arm back, at a fraction of a whole trial's cost.

    python -m services.experiments.paper_comparison.probe [--leaves FILE] [--set NAME=VALUE ...]
        [--seed S] [--out OUT.json] [--workers W]

W > 1 evaluates on a local Ray with that many workers (the same result, bit for bit).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import time
from pathlib import Path

from services.experiments.paper_comparison.run import (
    allocation_over_time,
    collected_and_unpacked,
    evaluate_on_layouts,
    leaves_sha256,
    report_seeds,
    subtask_shares,
)
from services.run.evaluators import LocalEvaluator, RayEvaluator, connect_ray
from services.run.experiment import ExperimentSpec
from services.run.pipeline import run_stage
from services.run.presets import parse_overrides
from worker.controllers import artefact as art
from worker.names import Experiment, FinalFitness, PresetName

RESULTS = Path(__file__).resolve().parents[3] / "docs" / "results" / PresetName.SMALL
DEFAULT_LEAVES = RESULTS / "probes" / "leaves" / "composite-F2-trial0.json"


def inputs_by_hash(path: Path, composite) -> dict:
    """What a probe ran on, by content: the file's SHA-256 and each leaf's (its document without provenance,
    services/run/stage_cache.py), so the record stays meaningful when the file moves or is replaced."""
    return {"file_sha256": hashlib.sha256(path.read_bytes()).hexdigest(), "leaves_sha256": leaves_sha256(composite)}


def main(leaves: Path, overrides: dict, seed: int, out: Path, workers: int = 1, log=print) -> dict:
    composite = art.load(leaves)
    if composite.kind != Experiment.COMPOSITE:
        raise SystemExit(f"{leaves}: not a composite artefact, so it has no leaves")
    frozen = {c.task: c for c in composite.children}
    spec = ExperimentSpec.make(Experiment.COMPOSITE, FinalFitness.F2, PresetName.SMALL, seed, overrides)
    plan = spec.stages()[-1]
    t0 = time.perf_counter()
    history = []

    def show(g):
        history.append(g.as_dict())
        log(f"generation {g.generation + 1}/{g.generations}: best {g.best:.2f} mean {g.mean:.2f}")

    if workers > 1:
        connect_ray(workers)
    evaluator = RayEvaluator(workers) if workers > 1 else LocalEvaluator()
    outcome = run_stage(spec, plan, frozen, evaluator, on_generation=show)
    seeds = report_seeds()
    episodes, windows = allocation_over_time(outcome.champion, seeds, 6000)
    collected, unpacked = collected_and_unpacked(episodes)
    rule = collected_and_unpacked(evaluate_on_layouts(outcome.champion, seeds, 6000, rule_allocation=True))
    result = {
        "leaves": str(leaves),
        "inputs": inputs_by_hash(leaves, composite),
        "overrides": overrides,
        "seed": seed,
        "allocation_world_steps": plan.world_steps(),
        "seconds": round(time.perf_counter() - t0),
        "heldout": outcome.heldout,
        "report": {"collected": collected, "unpacked": unpacked},
        "subtask_shares": subtask_shares(episodes),
        "shares_by_window": windows,
        "rule_allocation": {"collected": rule[0], "unpacked": rule[1]},
        "history": history,
    }
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2))
    log(
        json.dumps(
            {k: result[k] for k in ("overrides", "seed", "seconds", "report", "subtask_shares", "rule_allocation")}
        )
    )
    return result


if __name__ == "__main__":
    p = argparse.ArgumentParser(prog="python -m services.experiments.paper_comparison.probe")
    p.add_argument("--leaves", type=Path, default=DEFAULT_LEAVES, help="a composite artefact whose leaves to use")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="NAME=VALUE")
    p.add_argument("--seed", type=int, default=1000)
    p.add_argument("--out", type=Path, default=RESULTS / "probes" / "probe.json")
    p.add_argument("--workers", type=int, default=1)
    a = p.parse_args()
    main(a.leaves, parse_overrides(a.overrides), a.seed, a.out, a.workers, log=lambda m: print(m, flush=True))
