"""The calibration of F_ex's collision term: an override that reaches the exploration stage's workers only."""

import numpy as np
import pytest

from services.run.evaluators import LocalEvaluator
from services.run.experiment import ExperimentSpec
from services.run.pipeline import eval_spec, genome_length, run_stage
from worker.errors import ConfigError
from worker.evaluate import EvalSpec
from worker.fitness import fitness_function
from worker.sim.config import WorldConfig
from worker.sim.metrics import EpisodeResult

TINY = {"generations": 1, "lam": 3, "mu": 1, "steps_subtask": 80, "heldout": 1}


def _result(coverage=30.0, collisions=60):
    return EpisodeResult(
        steps=100,
        resources_collected=0,
        packages_unpacked=0,
        coverage=coverage,
        collisions=collisions,
        sum_d_ir=0.0,
        sum_d_rp=0.0,
        r_decomposition=0,
        r_transportation=0,
        steps_exploration=0,
        steps_decomposition=0,
        steps_transportation=0,
    )


def test_the_weight_scales_c_in_f_ex_and_the_default_counts_collisions_per_robot():
    r = _result()
    assert fitness_function("F_ex")(r) == pytest.approx(30.0 - 2.0)  # SPEC v2: w = 1/N, N = 30
    assert fitness_function("F_ex", None, n_robots=60)(r) == pytest.approx(30.0 - 1.0)
    assert fitness_function("F_ex", 1.0)(r) == 30.0 - 60  # SPEC v1: the swarm's total
    assert fitness_function("F_ex", 0)(r) == 30.0
    assert fitness_function("F2", 1.0)(r) == pytest.approx(3.0)
    for bad in (-1.0, float("nan"), float("inf"), "1"):
        with pytest.raises(ValueError, match="collision_weight"):
            fitness_function("F_ex", bad)


@pytest.mark.parametrize(
    "value, ok",
    [
        (0.5, True),
        (0, True),
        (100, True),
        (-0.1, False),
        (101.0, False),
        (True, False),
        ("0.5", False),
        (float("nan"), False),
    ],
)
def test_the_override_is_validated_and_named(value, ok):
    if ok:
        spec = ExperimentSpec.make("composite", "F2", "smoke", 1, {"collision_weight": value})
        assert spec.resolved().collision_weight == float(value)
    else:
        with pytest.raises(ConfigError, match="overrides.collision_weight"):
            ExperimentSpec.make("composite", "F2", "smoke", 1, {"collision_weight": value})


def test_only_the_stage_scored_by_f_ex_gets_the_weight():
    spec = ExperimentSpec.make("composite", "F2", "smoke", 1, {"collision_weight": 0.2})
    weights = {p.stage: p.collision_weight for p in spec.stages()}
    assert weights == {"exploration": 0.2, "decomposition": None, "transportation": None, "allocation": None}
    single = ExperimentSpec.make("single-a", "F1", "smoke", 1, {"collision_weight": 0.2})
    assert [p.collision_weight for p in single.stages()] == [None]
    default = ExperimentSpec.make("composite", "F2", "smoke", 1).stages()[0]
    assert default.collision_weight is None  # resolved by the worker to 1/N of its world
    with pytest.raises(ValueError, match="F_ex only"):
        EvalSpec("transportation", "F_tr", 10, collision_weight=0.5)


def test_an_exploration_stage_is_scored_with_the_weight_it_was_given():
    """From the run's overrides to the workers' score: the same genomes on the same layouts differ by (1 − w)·C."""
    genomes = np.random.default_rng(5).uniform(-1, 1, (2, genome_length("exploration")))
    seeds = np.array([11, 12], dtype=np.uint64)
    scored = {}
    for w in (1.0, 0.25):
        plan = ExperimentSpec.make("composite", "F2", "smoke", 3, {**TINY, "collision_weight": w}).stages()[0]
        scored[w] = LocalEvaluator().evaluate_batch(genomes, eval_spec(plan, {}, WorldConfig()), seeds)
    for paper, calibrated in zip(scored[1.0], scored[0.25]):
        collisions = np.array([e.collisions for e in paper.episodes])
        assert collisions.any()  # random networks in a packed nest do collide
        assert np.allclose(np.array(calibrated.episode_fitness) - paper.episode_fitness, 0.75 * collisions)


def test_a_stage_with_a_lower_weight_runs_end_to_end():
    spec = ExperimentSpec.make("composite", "F2", "smoke", 3, {**TINY, "collision_weight": 0.0})
    outcome = run_stage(spec, spec.stages()[0], {}, LocalEvaluator())
    assert outcome.champion.task == "exploration" and outcome.heldout["coverage"] >= 0
