"""An old database (schema 0001, the ES state in columns) upgrades to one state document per generation, and
a run it held half-done resumes to exactly the result of an uninterrupted run."""

from datetime import timedelta

import numpy as np
import sqlalchemy as sa
from alembic import command

from services.run.checkpoint import artefact_from
from services.run.coordinator import Coordinator
from services.run.evaluators import LocalEvaluator
from services.run.experiment import ExperimentSpec
from services.run.pipeline import run_experiment
from services.run.submit import submit
from storage.engine import alembic_config, current_revision, make_engine, upgrade
from storage.records import SUCCEEDED
from storage.repository import SqlRepository, utcnow
from tests.helpers import CrashAfter, sqlite_repository

SPEC = ExperimentSpec.make("single-a", "F2", "smoke", 13, {"generations": 4, "lam": 5, "steps_full": 80, "heldout": 1})


def _generation_columns(engine) -> set[str]:
    return {c["name"] for c in sa.inspect(engine).get_columns("generations")}


def test_an_old_database_upgrades_and_its_half_done_run_resumes_to_the_uninterrupted_result(tmp_path):
    url = f"sqlite:///{tmp_path / 'old.db'}"
    repo = sqlite_repository(url)
    run = submit(repo, SPEC)
    claimed = repo.claim_run("first", 30)
    Coordinator(CrashAfter(repo, 2), LocalEvaluator(), owner="first").execute(claimed)
    assert repo.get_run(run.id).generations_done == 2
    repo.engine.dispose()

    command.downgrade(alembic_config(url), "0001")  # the database as the previous version left it
    old = make_engine(url)
    assert current_revision(old) == "0001" and {"parents", "sigmas", "best_genome"} <= _generation_columns(old)
    old.dispose()

    upgrade(url)
    engine = make_engine(url)
    assert _generation_columns(engine) >= {"strategy", "state"} and "parents" not in _generation_columns(engine)
    later = SqlRepository(engine, clock=lambda: utcnow() + timedelta(minutes=5))  # the dead one's lease is over
    coordinator = Coordinator(later, LocalEvaluator(), owner="second", poll_seconds=0.1)
    coordinator.serve(exit_when_idle=True)
    coordinator.join()
    assert later.get_run(run.id).status == SUCCEEDED

    reference = run_experiment(SPEC, LocalEvaluator())["single-a"]
    stored = artefact_from(later.artefact(later.champion_of(run.id, "single-a").artefact_sha256))
    assert np.array_equal(stored.genome, reference.champion.genome)
    assert stored.provenance["heldout"] == reference.heldout
    assert [g.metrics["best"] for g in later.generations(run.id)] == [r.best for r in reference.history]
