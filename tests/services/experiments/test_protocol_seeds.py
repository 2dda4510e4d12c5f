"""docs/results/small/PROTOCOL.md: the tuning layouts, the report layouts, the v2 report layouts and every
training and held-out layout of the tuning and final runs are pairwise disjoint."""

import itertools

from services.experiments.paper_comparison.run import REPORT_SEED, report_seeds
from services.run.experiment import ExperimentSpec, heldout_seeds, training_seeds

TUNING_LAYOUTS, FINAL_LAYOUTS = 1_618_033, 1_414_213
SETTINGS = {
    "composite": [
        {},
        {"allocation_lam": 100, "allocation_episodes": 1},
        {"generations": 30, "allocation_generations": 17, "allocation_lam": 100, "allocation_episodes": 1},
    ],
    "single-a": [{}, {"mu": 10, "lam": 60, "generations": 40}, {"episodes": 1, "generations": 40}],
    "single-b": [{}, {"mu": 10, "lam": 60, "generations": 40}, {"episodes": 1, "generations": 40}],
}


def _run_layouts(seeds) -> set[int]:
    out = set()
    for seed, (experiment, settings) in itertools.product(seeds, SETTINGS.items()):
        for overrides in settings:
            for plan in ExperimentSpec.make(experiment, "F2", "small", seed, overrides).stages():
                out.update(int(s) for s in heldout_seeds(seed, plan))
                for g in range(plan.budget.generations):
                    out.update(int(s) for s in training_seeds(seed, plan, g).ravel())
    return out


def test_the_protocols_layout_sets_are_disjoint():
    sets = {
        "tuning": set(report_seeds(20, TUNING_LAYOUTS)),
        "report": set(report_seeds(20, FINAL_LAYOUTS)),
        "v2 report": set(report_seeds(20, REPORT_SEED)),
        "tuning runs": _run_layouts([5000, 5001]),
        "final runs": _run_layouts(range(3000, 3008)),
    }
    assert all(len(v) >= 20 for v in sets.values())
    for (a, x), (b, y) in itertools.combinations(sets.items(), 2):
        assert not x & y, f"{a} and {b} share layouts {sorted(x & y)[:5]}"
