"""Golden evolutions: every stage's champion genome and every generation's fitness of two smoke runs,
hashed, so that a change anywhere in the ES, the world or the controllers that alters one bit shows
(``python -m tests.services.run.golden.evolution`` rewrites the file; only a change that means to alter
behaviour may do that, and its commit says why)."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from services.run.evaluators import LocalEvaluator
from services.run.experiment import ExperimentSpec
from services.run.pipeline import run_experiment

PATH = Path(__file__).with_name("evolution.json")
RUNS = {"composite-F2": ("composite", "F2", 2), "single-b-F1": ("single-b", "F1", 3)}


def run_case(name: str) -> dict:
    experiment, fitness, seed = RUNS[name]
    outcomes = run_experiment(ExperimentSpec.make(experiment, fitness, "smoke", seed), LocalEvaluator())
    out = {}
    for stage in sorted(outcomes):
        o = outcomes[stage]
        history = [[r.generation, r.best, r.mean, r.worst, r.sigma_mean] for r in o.history]
        out[stage] = {
            "genome_sha256": hashlib.sha256(o.champion.genome.tobytes()).hexdigest(),
            "fitness": o.champion.provenance["fitness"],
            "history": history,
        }
    return out


if __name__ == "__main__":
    PATH.write_text(json.dumps({name: run_case(name) for name in RUNS}, indent=1, sort_keys=True) + "\n")
    print(f"wrote {PATH}")
