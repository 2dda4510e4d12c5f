"""Presets and their overrides (services/run/presets.py)."""

import json

import pytest

from services.run.experiment import ExperimentSpec
from services.run.presets import PRESETS, parse_overrides, resolve
from worker.errors import ConfigError
from worker.names import Experiment, FinalFitness, PresetName, Stage


def test_allocation_overrides_change_the_arbitrators_stage_alone():
    p = resolve(PresetName.SMALL, {"allocation_lam": 100, "allocation_episodes": 1, "generations": 5})
    small = PRESETS[PresetName.SMALL]
    assert (p.allocation.lam, p.allocation.episodes, p.allocation.mu) == (100, 1, small.allocation.mu)
    assert p.allocation.generations == 5 and p.composite.generations == 5  # the shared one applies to both
    assert (p.composite.lam, p.composite.episodes) == (small.composite.lam, small.composite.episodes)
    assert (p.single.lam, p.single.episodes) == (small.single.lam, small.single.episodes)
    # λ × episodes unchanged: the composite trial costs the same world steps (the budget ratio holds)
    plain = ExperimentSpec.make(Experiment.COMPOSITE, FinalFitness.F2, PresetName.SMALL, 0)
    moved = ExperimentSpec.make(
        Experiment.COMPOSITE, FinalFitness.F2, PresetName.SMALL, 0, {"allocation_lam": 100, "allocation_episodes": 1}
    )
    assert moved.world_steps() == plain.world_steps()
    plan = next(s for s in moved.stages() if s.stage == Stage.ALLOCATION)
    assert (plan.budget.lam, plan.budget.episodes) == (100, 1)


def test_bad_allocation_overrides_name_the_field():
    with pytest.raises(ConfigError, match="overrides.allocation_lam"):
        resolve(PresetName.SMALL, {"allocation_lam": 0})
    with pytest.raises(ConfigError, match="overrides.allocation_sigma: unknown override"):
        resolve(PresetName.SMALL, {"allocation_sigma": 1})


def test_set_pairs_are_parsed_as_the_commands_take_them():
    assert parse_overrides(["lam=100", "collision_weight=0.5", "common_layouts=true", "strategy=cma"]) == {
        "lam": 100,
        "collision_weight": 0.5,
        "common_layouts": True,
        "strategy": "cma",
    }
    with pytest.raises(ConfigError, match="--set: expects NAME=VALUE"):
        parse_overrides(["lam"])


def test_presets_show_prints_every_number_and_the_api_returns_the_same(capsys):
    from fastapi.testclient import TestClient

    from api.app import create_app
    from services.cli import main
    from services.run.preset_table import describe
    from services.settings import Settings
    from storage.memory import MemoryRepository

    small = describe(PresetName.SMALL)
    p = PRESETS[PresetName.SMALL]
    assert small["roles"]["single"] == {
        "mu": p.single.mu,
        "lam": p.single.lam,
        "generations": p.single.generations,
        "episodes": p.single.episodes,
        "heldout": p.single.heldout,
        "steps": p.steps_full,
    }
    assert small["roles"]["subtasks"]["steps"] == p.steps_subtask and small["sigma0"]["mu-lambda"] == 0.05
    assert (
        small["world_steps"][Experiment.COMPOSITE]
        == ExperimentSpec.make(Experiment.COMPOSITE, FinalFitness.F2, PresetName.SMALL, 0).world_steps()
    )
    assert main(["presets", "show", PresetName.SMALL]) == 0
    text = capsys.readouterr().out
    assert f"single     μ {p.single.mu:<3} λ {p.single.lam:<4} generations {p.single.generations}" in text
    assert "σ₀ 0.05" in text and "one composite trial" in text
    assert main(["presets", "show", "--json"]) == 0
    assert [t["preset"] for t in json.loads(capsys.readouterr().out)] == list(PRESETS)
    with TestClient(
        create_app(Settings(database_url="sqlite:///unused.db"), MemoryRepository()), base_url="http://127.0.0.1"
    ) as client:
        served = {t["preset"]: t for t in client.get("/api/v1/presets").json()}
    assert served[PresetName.SMALL] == json.loads(json.dumps(small))


def test_sigma0_is_an_override_that_reaches_every_stage_and_both_strategies():
    import numpy as np

    from services import es
    from services.run.evaluators import LocalEvaluator
    from services.run.pipeline import run_experiment
    from services.run.preset_table import describe

    spec = ExperimentSpec.make(Experiment.COMPOSITE, FinalFitness.F2, PresetName.SMOKE, 3, {"sigma0": 0.01})
    assert {p.sigma0 for p in spec.stages()} == {0.01}
    assert {
        p.sigma0 for p in ExperimentSpec.make(Experiment.SINGLE_A, FinalFitness.F2, PresetName.SMOKE, 3).stages()
    } == {None}
    rng = np.random.default_rng(0)
    assert set(es.strategy("mu-lambda").init(es.ESParams(2, 4, 5, sigma0=0.01), rng).sigmas) == {0.01}
    assert set(es.strategy("mu-lambda").init(es.ESParams(2, 4, 5), rng).sigmas) == {0.05}  # SPEC §6's
    assert es.strategy("cma").init(es.ESParams(2, 4, 5, sigma0=0.7), rng).best_sigma == 0.7
    with pytest.raises(ConfigError, match=r"overrides.sigma0: the \(μ,λ\)-ES keeps σ within 0.0001..0.2"):
        ExperimentSpec.make(Experiment.SINGLE_A, FinalFitness.F2, PresetName.SMALL, 3, {"sigma0": 0.5})
    assert resolve(PresetName.SMALL, {"sigma0": 0.5, "strategy": "cma"}).sigma0 == 0.5
    with pytest.raises(ConfigError, match="overrides.sigma0: must be a number"):
        resolve(PresetName.SMALL, {"sigma0": 0})

    # through a run: the offspring of the first generation mutate from σ₀ = 0.01, not 0.05
    small = {"generations": 1, "lam": 4, "steps_full": 50, "heldout": 1}
    sigma = {
        s0: run_experiment(
            ExperimentSpec.make(
                Experiment.SINGLE_A, FinalFitness.F2, PresetName.SMOKE, 3, {**small, **({"sigma0": s0} if s0 else {})}
            ),
            LocalEvaluator(),
        )[Stage.SINGLE_A]
        .history[0]
        .sigma_mean
        for s0 in (None, 0.01)
    }
    assert sigma[0.01] < 0.02 < 0.03 < sigma[None]
    assert describe(PresetName.SMALL)["sigma0"] == {"mu-lambda": 0.05, "cma": 0.3}


def test_the_f2_bootstrap_weight_is_an_override_of_f2_arms_only(tmp_path):
    from services.run.documents.compile import DocumentSpec, paper_document
    from services.run.evaluators import LocalEvaluator
    from services.run.pipeline import run_experiment

    spec = ExperimentSpec.make(Experiment.COMPOSITE, FinalFitness.F2, PresetName.SMOKE, 3, {"f2_bootstrap": 0.3})
    plans = {p.stage: p.fitness for p in spec.stages()}
    assert plans[Stage.ALLOCATION] == "sum:coverage=0.3,sum_d_ir=1.0,sum_d_rp=0.3"  # the subtasks keep theirs
    assert plans[Stage.EXPLORATION] == "F_ex"
    assert ExperimentSpec.make(Experiment.SINGLE_B, FinalFitness.F2, PresetName.SMOKE, 3).stages()[0].fitness == "F2"
    doc = DocumentSpec.make(
        paper_document(Experiment.COMPOSITE, FinalFitness.F2), PresetName.SMOKE, 3, {"sigma0": 0.02}
    )
    assert {p.sigma0 for p in doc.stages()} == {0.02}  # a document's run takes σ₀ too
    cma = paper_document(Experiment.SINGLE_B, FinalFitness.F2)
    cma["tree"]["evolution"] = {"strategy": "cma"}  # a node of its own strategy: checked against its bounds
    assert DocumentSpec.make(cma, PresetName.SMOKE, 3, {"sigma0": 0.5}).stages()[0].sigma0 == 0.5
    with pytest.raises(ConfigError, match="overrides.sigma0"):
        DocumentSpec.make(paper_document(Experiment.SINGLE_B, FinalFitness.F2), PresetName.SMOKE, 3, {"sigma0": 0.5})
    with pytest.raises(ConfigError, match="overrides.f2_bootstrap: only F2 has bootstrapping terms"):
        ExperimentSpec.make(Experiment.SINGLE_B, FinalFitness.F1, PresetName.SMOKE, 3, {"f2_bootstrap": 0.3})
    with pytest.raises(ConfigError, match="overrides.f2_bootstrap: a document names each node's fitness"):
        DocumentSpec.make(
            paper_document(Experiment.SINGLE_B, FinalFitness.F2), PresetName.SMOKE, 3, {"f2_bootstrap": 0.3}
        )
    with pytest.raises(ConfigError, match="overrides.f2_bootstrap: must be a number in 0.0..10.0"):
        resolve(PresetName.SMALL, {"f2_bootstrap": -1})

    # weight 0: the single network trains, and its champion is chosen, on ΣD_ir alone
    tiny = {"generations": 1, "lam": 4, "steps_full": 50, "heldout": 2, "f2_bootstrap": 0.0}
    out = run_experiment(
        ExperimentSpec.make(Experiment.SINGLE_B, FinalFitness.F2, PresetName.SMOKE, 3, tiny), LocalEvaluator()
    )[Stage.SINGLE_B]
    assert out.champion.provenance["fitness_function"] == "sum:coverage=0.0,sum_d_ir=1.0,sum_d_rp=0.0"
    assert out.heldout["episode_fitness"] == [e["sum_d_ir"] for e in out.heldout["episodes"]]

    # stored, its champion is labelled with the sum it was chosen on, never ranked as the paper's F2; and it
    # imports as a reference with that label
    from services.run.coordinator import Coordinator
    from services.run.references import import_champions
    from services.run.submit import submit
    from tests.helpers import sqlite_repository
    from worker.controllers import artefact as art

    repo = sqlite_repository(f"sqlite:///{tmp_path / 'f2b.db'}")
    run = submit(repo, ExperimentSpec.make(Experiment.SINGLE_B, FinalFitness.F2, PresetName.SMOKE, 3, tiny))
    coordinator = Coordinator(repo, LocalEvaluator(), poll_seconds=0.1)
    coordinator.serve(exit_when_idle=True)
    coordinator.join()
    stored = repo.champion_of(run.id, Stage.SINGLE_B)
    assert stored.final_fitness == stored.fitness_function == "sum:coverage=0.0,sum_d_ir=1.0,sum_d_rp=0.0"
    assert repo.champions(final_fitness=FinalFitness.F2)[1] == 0
    art.save(art.loads(repo.artefact(stored.artefact_sha256)), tmp_path / "f2b.json")
    other = sqlite_repository(f"sqlite:///{tmp_path / 'other.db'}")
    (done,) = import_champions(other, [tmp_path / "f2b.json"])
    assert done.champion.final_fitness == "sum:coverage=0.0,sum_d_ir=1.0,sum_d_rp=0.0"
