"""The stage cache: a stage another run has evolved with the same plan, seed, frozen champions and world is
taken from the store, bit for bit what evolving it again gives, and a run that takes it still resumes to
the uninterrupted result."""

from dataclasses import replace
from datetime import timedelta

import numpy as np
import pytest
import sqlalchemy as sa

from services.run.checkpoint import artefact_from
from services.run.coordinator import Coordinator
from services.run.evaluators import LocalEvaluator
from services.run.experiment import ExperimentSpec
from services.run.pipeline import run_experiment, software
from services.run.stage_cache import stage_key
from services.run.submit import submit
from storage.engine import alembic_config, current_revision, make_engine, upgrade
from storage.memory import MemoryRepository
from storage.records import SUCCEEDED
from storage.repository import SqlRepository, utcnow
from tests.helpers import CrashAfter, sqlite_repository
from worker.controllers.artefact import elman_artefact
from worker.sim.config import WorldConfig

LEAVES = ("exploration", "decomposition", "transportation")
SHORT = {"steps_subtask": 60, "steps_full": 80}


def _spec(fitness: str, seed: int = 21, **overrides) -> ExperimentSpec:
    return ExperimentSpec.make("composite", fitness, "smoke", seed, {**SHORT, **overrides})


def _serve(repo, **kwargs) -> None:
    coordinator = Coordinator(repo, LocalEvaluator(), poll_seconds=0.05, max_runs=1, **kwargs)
    coordinator.serve(exit_when_idle=True)
    coordinator.join()


def _champion(repo, run_id, stage):
    champ = repo.champion_of(run_id, stage)
    return artefact_from(repo.artefact(champ.artefact_sha256)), champ


def _same_outcome(repo, run_id, reference) -> None:
    """Every stage's champion genome, held-out result and history equal an uncached run's."""
    history = [g.metrics for g in repo.generations(run_id, limit=10_000)]
    for stage, outcome in reference.items():
        artefact, champ = _champion(repo, run_id, stage)
        assert np.array_equal(artefact.genome, outcome.champion.genome), stage
        assert champ.heldout == outcome.heldout, stage
        assert [m["best"] for m in history if m["stage"] == stage] == [r.best for r in outcome.history], stage
    top, _ = _champion(repo, run_id, "allocation")
    for child, stage in zip(top.children, LEAVES):
        assert np.array_equal(child.genome, reference[stage].champion.genome)


def test_composite_f2_takes_composite_f1s_leaves_and_ends_as_if_it_had_evolved_them():
    repo = MemoryRepository()
    f1 = submit(repo, _spec("F1"), "composite-F1")
    f2 = submit(repo, _spec("F2"), "composite-F2")
    _serve(repo)
    assert repo.get_run(f1.id).status == repo.get_run(f2.id).status == SUCCEEDED
    assert repo.stage_sources(f1.id) == {}
    assert repo.stage_sources(f2.id) == {stage: f1.id for stage in LEAVES}  # the arbitrator's stage differs
    _same_outcome(repo, f2.id, run_experiment(_spec("F2"), LocalEvaluator()))
    # the run computed only its arbitrator's stage, and says so in its world steps
    allocation = next(p for p in _spec("F2").stages() if p.stage == "allocation")
    run = repo.get_run(f2.id)
    assert run.world_steps_done == run.world_steps_total == allocation.world_steps()
    assert run.generations_done == run.generations_total


def test_a_changed_leaf_budget_is_another_key_and_an_arbitrator_only_change_keeps_the_leaves():
    repo = MemoryRepository()
    base = submit(repo, _spec("F2"), "base")
    more = submit(repo, _spec("F2", generations=3), "leaves changed")
    arbitrator = submit(repo, _spec("F2", allocation_lam=6), "arbitrator changed")
    other_seed = submit(repo, _spec("F2", seed=22), "another seed")
    _serve(repo)
    assert repo.stage_sources(base.id) == {} and repo.stage_sources(more.id) == {}
    assert repo.stage_sources(other_seed.id) == {}
    assert repo.stage_sources(arbitrator.id) == {stage: base.id for stage in LEAVES}
    _same_outcome(repo, arbitrator.id, run_experiment(_spec("F2", allocation_lam=6), LocalEvaluator()))


def test_with_the_cache_off_every_stage_is_evolved():
    repo = MemoryRepository()
    submit(repo, _spec("F1"), "composite-F1")
    f2 = submit(repo, _spec("F2"), "composite-F2")
    _serve(repo, stage_cache=False)
    assert repo.stage_sources(f2.id) == {}
    _same_outcome(repo, f2.id, run_experiment(_spec("F2"), LocalEvaluator()))


def test_a_run_that_took_cached_leaves_and_died_resumes_to_the_uninterrupted_result(tmp_path):
    url = f"sqlite:///{tmp_path / 'cache.db'}"
    repo = sqlite_repository(url)
    f1 = submit(repo, _spec("F1"), "composite-F1")
    _serve(repo)
    f2 = submit(repo, _spec("F2"), "composite-F2")
    claimed = repo.claim_run("first", 30)
    Coordinator(CrashAfter(repo, 1), LocalEvaluator(), owner="first").execute(claimed)
    assert repo.stage_sources(f2.id) == {stage: f1.id for stage in LEAVES}
    assert [g.stage for g in repo.generations(f2.id)].count("allocation") == 1  # died in its own stage

    later = SqlRepository(repo.engine, clock=lambda: utcnow() + timedelta(minutes=5))  # the lease is over
    _serve(later)
    assert later.get_run(f2.id).status == SUCCEEDED
    _same_outcome(later, f2.id, run_experiment(_spec("F2"), LocalEvaluator()))


def test_the_key_is_what_fixes_the_outcome_and_not_where_a_champion_came_from():
    plans = {p.stage: p for p in _spec("F2").stages()}
    leaf = elman_artefact(
        "exploration", np.linspace(-0.5, 0.5, _genes("exploration")), 0.05, provenance={"run_id": "one"}
    )
    frozen = {"exploration": leaf}
    world, sw = WorldConfig(), software()
    key = stage_key(21, plans["decomposition"], frozen, world, sw)
    assert key == stage_key(
        21, plans["decomposition"], {"exploration": replace(leaf, provenance={"run_id": "two"})}, world, sw
    )
    changed = replace(leaf, genome=leaf.genome.copy())
    changed.genome[0] = 0.25
    others = [
        stage_key(22, plans["decomposition"], frozen, world, sw),
        stage_key(21, replace(plans["decomposition"], steps=61), frozen, world, sw),
        stage_key(21, plans["decomposition"], {"exploration": changed}, world, sw),
        stage_key(21, plans["decomposition"], frozen, replace(world, n_robots=31), sw),
        stage_key(21, plans["decomposition"], frozen, world, {**sw, "numpy": "0.0"}),
        stage_key(21, plans["transportation"], frozen, world, sw),
    ]
    assert len({key, *others}) == 1 + len(others)


def _genes(stage: str) -> int:
    from services.run.pipeline import genome_length

    return genome_length(stage)


def test_a_database_of_revision_0002_upgrades_to_the_cache_and_its_old_stages_are_never_handed_out(tmp_path):
    url = f"sqlite:///{tmp_path / 'old.db'}"
    repo = sqlite_repository(url)
    f1 = submit(repo, _spec("F1"), "composite-F1")
    _serve(repo)
    repo.engine.dispose()
    command_downgrade(url, "0002")
    old = make_engine(url)
    assert current_revision(old) == "0002"
    assert "cache_key" not in {c["name"] for c in sa.inspect(old).get_columns("stages")}
    old.dispose()

    upgrade(url)
    repo = SqlRepository(make_engine(url))
    assert repo.get_run(f1.id).status == SUCCEEDED and repo.champion_of(f1.id, "allocation") is not None
    f2 = submit(repo, _spec("F2"), "composite-F2")
    _serve(repo)
    assert repo.stage_sources(f2.id) == {}  # a stage stored without its key is evolved again


def command_downgrade(url: str, revision: str) -> None:
    from alembic import command

    command.downgrade(alembic_config(url), revision)


def test_the_models_are_what_the_migrations_make(tmp_path):
    from alembic.autogenerate import compare_metadata
    from alembic.migration import MigrationContext

    from storage.models import Base

    url = f"sqlite:///{tmp_path / 'fresh.db'}"
    upgrade(url)
    with make_engine(url).connect() as conn:
        assert compare_metadata(MigrationContext.configure(conn), Base.metadata) == []


@pytest.mark.parametrize("env, expected", [(None, True), ("false", False)])
def test_the_service_setting_turns_the_cache_off(tmp_path, monkeypatch, env, expected):
    from services.run.runtime import build_coordinator

    if env is not None:
        monkeypatch.setenv("SWARMEVO_STAGE_CACHE", env)
    coordinator = build_coordinator(database_url=f"sqlite:///{tmp_path / 'svc.db'}", workers=1)
    assert coordinator.stage_cache is expected
