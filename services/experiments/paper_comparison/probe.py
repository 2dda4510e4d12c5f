"""Probe: does the arbitrator learn to allocate good leaves when it is given more generations?

Takes the calibrated composite-F2 trial 0 of `calibrated/` (its three leaves, evolved with
collision_weight = 1/30), evolves the allocation stage again with the small preset's budget but
GENERATIONS generations (same seed: the first 20 are those of the run), and evaluates the champion on the
comparison's 20 report layouts, beside the same leaves under the rule allocation.

    python -m services.experiments.paper_comparison.probe [GENERATIONS] [OUT.json] [WORKERS]

(Its input was evolved under SPEC v1; under v2 loading it stops with a SensorVersionError, as it should.)

WORKERS > 1 evaluates on a local Ray with that many workers (the same result, bit for bit).
"""

import json
import sys
import time
from pathlib import Path

from services.experiments.paper_comparison.run import collected_and_unpacked, evaluate_on_layouts, report_seeds
from services.run.evaluators import LocalEvaluator, RayEvaluator, connect_ray
from services.run.experiment import ExperimentSpec
from services.run.pipeline import run_stage
from worker.controllers import artefact as art
from worker.names import Experiment, FinalFitness, PresetName

HERE = Path(__file__).resolve().parents[3] / "docs" / "results" / PresetName.SMALL / "v1"
"""The v1 report's folder: its calibrated champions are the probe's input, its JSON files the probe's output."""


def main(generations: int, out: Path, workers: int = 1) -> dict:
    composite = art.load(HERE / "calibrated" / "composite-F2-trial0.json")
    frozen = {c.task: c for c in composite.children}
    spec = ExperimentSpec.make(Experiment.COMPOSITE, FinalFitness.F2, PresetName.SMALL, 1000,
                               {"collision_weight": 1 / 30, "generations": generations})
    plan = spec.stages()[-1]
    t0 = time.perf_counter()
    history = []

    def show(g):
        history.append(g.as_dict())
        print(f"generation {g.generation + 1}/{g.generations}: best {g.best:.2f} mean {g.mean:.2f}", flush=True)

    if workers > 1:
        connect_ray(workers)
    evaluator = RayEvaluator(workers) if workers > 1 else LocalEvaluator()
    outcome = run_stage(spec, plan, frozen, evaluator, on_generation=show)
    seeds = report_seeds()
    collected, unpacked = collected_and_unpacked(evaluate_on_layouts(outcome.champion, seeds, 6000))
    rule = collected_and_unpacked(evaluate_on_layouts(outcome.champion, seeds, 6000, rule_allocation=True))
    result = {"generations": generations, "seconds": round(time.perf_counter() - t0),
              "heldout": outcome.heldout, "report": {"collected": collected, "unpacked": unpacked},
              "rule_allocation": {"collected": rule[0], "unpacked": rule[1]}, "history": history}
    out.write_text(json.dumps(result, indent=2))
    print(json.dumps({k: result[k] for k in ("generations", "seconds", "report", "rule_allocation")}))
    return result


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 60,
         Path(sys.argv[2]) if len(sys.argv) > 2 else HERE / "arbitrator_probe.json",
         int(sys.argv[3]) if len(sys.argv) > 3 else 1)
