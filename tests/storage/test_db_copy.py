"""``swarmevo db copy``: the committed comparison database into PostgreSQL and back with identical content, a
half-done run resumed from its PostgreSQL copy to exactly the uninterrupted result, and the refusals (a
destination that is not empty, a source under a live lease, an old schema, the same database twice)."""

import shutil
import sqlite3
from datetime import timedelta
from pathlib import Path

import numpy as np
import pytest

from services.run.checkpoint import artefact_from
from services.run.coordinator import Coordinator
from services.run.evaluators import LocalEvaluator
from services.run.experiment import ExperimentSpec
from services.run.pipeline import run_experiment
from services.run.references import import_champions
from services.run.submit import submit
from storage.copy import content_hashes
from storage.door import open_repository
from storage.engine import make_engine, upgrade
from storage.records import SUCCEEDED
from storage.repository import utcnow
from tests.helpers import ROOT, CrashAfter, sqlite_repository, swarmevo

COMMITTED = ROOT / "docs/results/small/runs-f2/comparison.db"
SPEC = ExperimentSpec.make("single-a", "F2", "smoke", 17, {"generations": 4, "lam": 5, "steps_full": 80, "heldout": 1})


def _hashes(url: str):
    engine = make_engine(url)
    try:
        return content_hashes(engine)
    finally:
        engine.dispose()


def _committed_copy(tmp_path: Path) -> str:
    """The committed database at this swarmevo's schema (it was written at revision 0002)."""
    path = tmp_path / "committed.db"
    shutil.copyfile(COMMITTED, path)
    url = f"sqlite:///{path}"
    upgrade(url)
    return url


@pytest.mark.postgres
def test_the_committed_comparison_goes_to_postgresql_and_back_unchanged(tmp_path, postgres):
    source = _committed_copy(tmp_path)
    before = _hashes(source)
    assert {t.table: t.rows for t in before}["generations"] == 360
    pg = postgres()

    there = swarmevo("db", "copy", source.removeprefix("sqlite:///"), pg)
    assert there.returncode == 0, there.stderr
    assert "copied 423 rows of 8 tables" in there.stdout and "generations" in there.stdout
    assert _hashes(pg) == before
    back = swarmevo("db", "copy", pg, str(tmp_path / "back.db"))
    assert back.returncode == 0, back.stderr
    assert _hashes(f"sqlite:///{tmp_path / 'back.db'}") == before
    assert _hashes(source) == before  # the source is only read

    # the service reads the copy as it read the original
    a, b = open_repository(source, check=False), open_repository(pg, check=False)
    assert a.list_runs() == b.list_runs()
    assert a.champions(limit=100) == b.champions(limit=100)
    run = a.list_runs()[0][0]
    assert a.generations(run.id) == b.generations(run.id)
    # PostgreSQL's id sequence goes on after the copied champions
    (done,) = import_champions(b, [ROOT / "docs/results/small/depth-2/champions/composite-F2-depth-2.json"])
    assert done.created and done.champion.id == 1 + max(c.id for c in a.champions(limit=100)[0])
    for repo in (a, b):
        repo.engine.dispose()


@pytest.mark.postgres
def test_a_half_done_run_resumes_from_its_postgresql_copy_to_the_uninterrupted_result(tmp_path, postgres):
    path = tmp_path / "half.db"
    repo = sqlite_repository(f"sqlite:///{path}")
    run = submit(repo, SPEC)
    claimed = repo.claim_run("first", 600)
    Coordinator(CrashAfter(repo, 2), LocalEvaluator(), owner="first", lease_seconds=600).execute(claimed)
    assert repo.get_run(run.id).generations_done == 2
    pg = postgres()

    refused = swarmevo("db", "copy", str(path), pg)  # the dead coordinator's lease has not run out yet
    assert refused.returncode == 2
    assert f"run {run.id} is RUNNING under a live lease of first" in refused.stderr
    assert all(t.rows == 0 for t in _hashes(pg))  # nothing of it was written

    with sqlite3.connect(path) as db:  # ten minutes on: the dead coordinator's lease has run out
        db.execute("UPDATE runs SET lease_expires_at = ?", ((utcnow() - timedelta(seconds=1)).isoformat(" "),))
    copied = swarmevo("db", "copy", str(path), pg)
    assert copied.returncode == 0, copied.stderr
    repo.engine.dispose()

    resumed = open_repository(pg, check=False)
    coordinator = Coordinator(resumed, LocalEvaluator(), owner="second", poll_seconds=0.1)
    coordinator.serve(exit_when_idle=True)
    coordinator.join()
    assert resumed.get_run(run.id).status == SUCCEEDED
    reference = run_experiment(SPEC, LocalEvaluator())["single-a"]
    stored = artefact_from(resumed.artefact(resumed.champion_of(run.id, "single-a").artefact_sha256))
    assert np.array_equal(stored.genome, reference.champion.genome)
    assert stored.provenance["heldout"] == reference.heldout
    assert [g.metrics["best"] for g in resumed.generations(run.id)] == [r.best for r in reference.history]
    assert [g.index for g in resumed.generations(run.id)] == list(range(4))
    resumed.engine.dispose()


def test_db_copy_refuses_what_it_cannot_copy_faithfully(tmp_path):
    source = _committed_copy(tmp_path)
    src = source.removeprefix("sqlite:///")
    full = tmp_path / "full.db"
    assert swarmevo("db", "copy", src, str(full)).returncode == 0
    before = _hashes(f"sqlite:///{full}")

    again = swarmevo("db", "copy", src, str(full))
    assert again.returncode == 2 and "is not empty (its" in again.stderr
    assert _hashes(f"sqlite:///{full}") == before

    same = swarmevo("db", "copy", src, source)
    assert same.returncode == 2 and "are the same database" in same.stderr
    missing = swarmevo("db", "copy", str(tmp_path / "nope.db"), str(tmp_path / "x.db"))
    assert missing.returncode == 2 and "nope.db does not exist" in missing.stderr
    memory = swarmevo("db", "copy", src, "sqlite://")
    assert memory.returncode == 2 and "in-memory" in memory.stderr

    old = tmp_path / "old.db"
    shutil.copyfile(COMMITTED, old)
    stale = swarmevo("db", "copy", str(old), str(tmp_path / "new.db"))
    assert stale.returncode == 2 and "schema revision 0002" in stale.stderr and "db upgrade" in stale.stderr
    assert not (tmp_path / "new.db").exists()  # refused before a destination was made

    junk = tmp_path / "junk.db"
    junk.write_bytes(b"not a database at all" * 100)
    bad = swarmevo("db", "copy", str(junk), str(tmp_path / "y.db"))
    assert bad.returncode == 2 and "is not a SQLite database" in bad.stderr


def test_a_copy_that_reads_back_otherwise_is_rolled_back_whole(tmp_path):
    source = _committed_copy(tmp_path)
    dst = tmp_path / "tampered.db"
    assert swarmevo("db", "upgrade", "--database-url", f"sqlite:///{dst}").returncode == 0
    with sqlite3.connect(dst) as db:  # the destination changes what it is given: the check must see it
        db.execute(
            "CREATE TRIGGER tamper AFTER INSERT ON runs BEGIN UPDATE runs SET name = name || '!' WHERE id = NEW.id; END"
        )
    refused = swarmevo("db", "copy", source.removeprefix("sqlite:///"), str(dst))
    assert refused.returncode == 2 and "the copy of runs differs from its source" in refused.stderr
    assert "nothing was committed" in refused.stderr
    assert all(t.rows == 0 for t in _hashes(f"sqlite:///{dst}"))


def test_sql_null_and_json_null_stay_what_they_were(tmp_path):
    source = _committed_copy(tmp_path)
    path = source.removeprefix("sqlite:///")
    with sqlite3.connect(path) as db:
        run = db.execute("SELECT id FROM runs LIMIT 1").fetchone()[0]
        for index, episodes in ((0, None), (1, "null"), (2, '[{"fitness": 1.5}]')):
            db.execute(
                "INSERT INTO candidates VALUES (?, 'single-a', 99, ?, x'00', 0.1, NULL, ?, 0, NULL)",
                (run, index, episodes),
            )
    assert swarmevo("db", "copy", path, str(tmp_path / "b.db")).returncode == 0
    query = 'SELECT "index", episodes IS NULL, episodes FROM candidates ORDER BY "index"'
    with sqlite3.connect(path) as a, sqlite3.connect(tmp_path / "b.db") as b:
        assert a.execute(query).fetchall() == b.execute(query).fetchall()
        assert [row[1] for row in b.execute(query)] == [1, 0, 0]
