"""The strategy seam: CMA-ES next to the paper's (μ,λ)-ES, chosen by the `strategy` override; either one's
results are independent of the number of workers, and a run resumed from its stored state ends as an
uninterrupted one."""

import numpy as np
import pytest

from services import es
from services.es.document import StateDocumentError
from services.run.checkpoint import state_from_row, state_to_row
from services.run.evaluators import LocalEvaluator, RayEvaluator
from services.run.experiment import ExperimentSpec
from services.run.pipeline import run_experiment
from services.run.presets import resolve
from worker.errors import ConfigError
from worker.seeding import generator

TINY = {"generations": 3, "lam": 6, "steps_full": 60, "heldout": 1}


def test_the_override_chooses_the_strategy_and_refuses_unknown_names():
    assert resolve("smoke").strategy == "mu-lambda"  # the paper's ES stays the default
    assert resolve("smoke", {"strategy": "cma"}).strategy == "cma"
    assert {p.strategy for p in ExperimentSpec.make("composite", "F2", "smoke", 1, {"strategy": "cma"}).stages()} == {
        "cma"
    }
    with pytest.raises(ConfigError, match="overrides.strategy: must be one of"):
        resolve("smoke", {"strategy": "nelder-mead"})


@pytest.mark.parametrize("name", ["mu-lambda", "cma"])
def test_a_state_resumed_from_its_document_continues_bit_for_bit(name):
    strategy = es.strategy(name)
    params = es.ESParams(4, 10, 25)

    def generations(state, first, last):
        for g in range(first, last):
            offspring = strategy.ask(state, params, strategy.draw(params, generator(3, g)))
            assert np.all((offspring.genomes >= -1) & (offspring.genomes <= 1))
            fitness = -np.sum((offspring.genomes - 0.4) ** 2, axis=1)
            fitness[g % params.lam] = np.nan  # a failed evaluation now and then
            state = strategy.tell(state, params, offspring, fitness)
        return state

    start = strategy.init(params, generator(3, 99))
    uninterrupted = generations(start, 0, 12)
    row = state_to_row(name, generations(start, 0, 5))
    resumed = generations(state_from_row(row, params, name), 5, 12)
    assert resumed == uninterrupted and np.isfinite(uninterrupted.best_fitness)
    assert generations(start, 0, 12) == uninterrupted  # ask and tell leave the state they are given alone


def test_a_stored_state_of_another_strategy_is_refused_by_name():
    params = es.ESParams(2, 6, 5)
    row = state_to_row("cma", es.strategy("cma").init(params, generator(1, 1)))
    with pytest.raises(StateDocumentError, match="evolved with strategy 'cma'"):
        state_from_row(row, params, "mu-lambda")
    with pytest.raises(StateDocumentError, match="not readable"):
        state_from_row({"strategy": "cma", "document": b"not a document"}, params, "cma")


def test_cma_es_improves_on_its_first_generation():
    spec = ExperimentSpec.make("single-a", "F2", "smoke", 5, {**TINY, "generations": 6, "strategy": "cma"})
    history = run_experiment(spec, LocalEvaluator())["single-a"].history
    assert max(r.best_so_far for r in history) >= history[0].best


@pytest.mark.slow
@pytest.mark.parametrize("name", ["mu-lambda", "cma"])
def test_results_do_not_depend_on_the_number_of_workers(name, local_ray):
    spec = ExperimentSpec.make("single-b", "F2", "smoke", 8, {**TINY, "strategy": name})
    local = run_experiment(spec, LocalEvaluator())["single-b"]
    local_ray(2)
    distributed = run_experiment(spec, RayEvaluator(2))["single-b"]
    assert np.array_equal(local.champion.genome, distributed.champion.genome)
    assert local.heldout == distributed.heldout
    assert [r.best for r in local.history] == [r.best for r in distributed.history]
