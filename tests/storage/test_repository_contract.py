"""One contract, run against the in-memory and the SQLite repository."""

import sqlite3

import pytest
from sqlalchemy import make_url

from storage.engine import ensure_schema, make_engine, upgrade
from storage.memory import MemoryRepository
from storage.records import CANCELLED, QUEUED, RUNNING, SUCCEEDED, LeaseLost, NotFound, SchemaOutOfDate
from storage.repository import CandidateResultRow, NewChampion, SqlRepository
from tests.helpers import Clock

SPEC = {"experiment": "composite", "fitness": "F2", "preset": "smoke", "seed": 1, "overrides": {}}
STATE = {"strategy": "mu-lambda", "document": b"\x00opaque to storage\x01" * 4}


@pytest.fixture
def clock():
    return Clock()


@pytest.fixture(params=["memory", "sqlite", pytest.param("postgres", marks=pytest.mark.postgres)])
def repo(request, tmp_path, clock):
    if request.param == "memory":
        yield MemoryRepository(clock)
        return
    if request.param == "postgres":
        url = request.getfixturevalue("postgres")()
    else:
        url = f"sqlite:///{tmp_path / 'db.sqlite'}"
    engine = make_engine(url)
    ensure_schema(engine, url)
    yield SqlRepository(engine, clock)
    engine.dispose()  # the server's connections given back, test by test


def test_runs_are_created_listed_and_filtered(repo):
    a = repo.create_run("a", SPEC, 8, 1000)
    b = repo.create_run("b", {**SPEC, "experiment": "single-a"}, 2, 10)
    assert repo.get_run(a.id) == a and a.status == QUEUED
    runs, count = repo.list_runs()
    assert count == 2 and {r.id for r in runs} == {a.id, b.id}
    assert [r.id for r in repo.list_runs(experiment="single-a")[0]] == [b.id]
    assert repo.list_runs(limit=1)[1] == 2 and len(repo.list_runs(limit=1)[0]) == 1
    with pytest.raises(NotFound):
        repo.get_run("nope")


def test_claim_lease_heartbeat_and_takeover(repo, clock):
    run = repo.create_run("a", SPEC, 8, 1000)
    claimed = repo.claim_run("c1", lease_seconds=0.3)
    assert claimed.id == run.id and claimed.status == RUNNING and claimed.lease_owner == "c1"
    assert repo.claim_run("c2", 0.3) is None  # leased
    assert repo.renew_lease(run.id, "c1", 0.3)
    assert not repo.renew_lease(run.id, "c2", 0.3)
    clock.advance(0.4)
    taken = repo.claim_run("c2", 5)
    assert taken.id == run.id and taken.lease_owner == "c2"
    with pytest.raises(LeaseLost):
        repo.save_candidates(run.id, "c1", "exploration", 0, [(0, b"x", 0.1)])


def test_candidates_results_and_generations_are_idempotent(repo):
    run = repo.create_run("a", SPEC, 8, 1000)
    repo.claim_run("c", 30)
    rows = [(i, bytes([i]) * 8, 0.05) for i in range(3)]
    repo.save_candidates(run.id, "c", "exploration", 0, rows)
    repo.save_candidates(run.id, "c", "exploration", 0, rows)  # again: no duplicates
    assert [c.index for c in repo.candidates(run.id, "exploration", 0)] == [0, 1, 2]
    repo.record_results(run.id, "c", "exploration", 0, [CandidateResultRow(1, 2.5, [{"a": 1}], 1, None)])
    repo.record_results(run.id, "c", "exploration", 0, [CandidateResultRow(1, 2.5, [{"a": 1}], 1, None)])
    c1 = repo.candidates(run.id, "exploration", 0)[1]
    assert (c1.fitness, c1.episodes, c1.attempts, c1.genome) == (2.5, [{"a": 1}], 1, b"\x01" * 8)
    with pytest.raises(NotFound):
        repo.record_results(run.id, "c", "exploration", 0, [CandidateResultRow(9, 1.0, None, 1, None)])
    g0 = repo.commit_generation(run.id, "c", "exploration", 0, STATE, {"best": 2.5}, {"generations_done": 1})
    again = repo.commit_generation(run.id, "c", "exploration", 0, STATE, {"best": 9.9}, {"generations_done": 1})
    assert again.metrics == {"best": 2.5} and again.seq == g0.seq == 0
    g1 = repo.commit_generation(run.id, "c", "exploration", 1, STATE, {"best": 3.0}, {"generations_done": 2})
    assert g1.seq == 1 and g1.state["document"] == STATE["document"]
    assert repo.last_generation(run.id, "exploration").index == 1
    assert [g.index for g in repo.generations(run.id, after=0)] == [1]
    assert repo.get_run(run.id).generations_done == 2
    # the progress view's rows: the same generations, metrics and times, without the ES state
    light = repo.generation_metrics(run.id, after=-1)
    assert [(x.stage, x.index, x.seq, x.metrics, x.committed_at) for x in light] == [
        (g.stage, g.index, g.seq, g.metrics, g.committed_at) for g in repo.generations(run.id)
    ]
    assert not hasattr(light[0], "state") and [x.seq for x in repo.generation_metrics(run.id, after=0)] == [1]


def test_champions_are_committed_with_their_generation_and_queried(repo):
    run = repo.create_run("a", SPEC, 8, 1000)
    repo.claim_run("c", 30)
    for stage, score in (("exploration", 5.0), ("allocation", 9.0)):
        champ = NewChampion(
            stage,
            "composite",
            "F_ex" if stage == "exploration" else "F2",
            "F2",
            score,
            {"seeds": [1], "resources_collected": 1.0},
            f"{stage:0<64}"[:64],
            '{"doc": 1}',
        )
        repo.commit_generation(run.id, "c", stage, 0, STATE, {}, {}, champion=champ)
    rows, count = repo.champions(experiment="composite")
    assert count == 2 and [c.stage for c in rows] == ["allocation", "exploration"]  # by held-out fitness
    assert repo.champions(stage="exploration")[0][0].heldout_fitness == 5.0
    weighted = "sum:coverage=0.1,sum_d_ir=1.0,sum_d_rp=0.1"  # a document's fitness: longer than F2 (0006)
    repo.commit_generation(
        run.id,
        "c",
        "transportation",
        0,
        STATE,
        {},
        {},
        champion=NewChampion(
            "transportation", "composite", weighted, weighted, 1.0, {"seeds": [1]}, "t" * 64, '{"doc": 2}'
        ),
    )
    assert repo.champion_of(run.id, "transportation").fitness_function == weighted
    top = repo.champion_of(run.id, "allocation")
    assert repo.get_champion(top.id) == top and repo.artefact(top.artefact_sha256) == '{"doc": 1}'
    with pytest.raises(NotFound):
        repo.get_champion(999)


def test_an_imported_champion_is_a_finished_run_with_its_reference_once(repo):
    champ = NewChampion(
        "allocation", "composite", "F2", "F2", 275.3, {"seeds": [1], "resources_collected": 9.4}, "c" * 64, '{"doc": 2}'
    )
    spec = {**SPEC, "preset": "small", "reference": {"source": "composite-F2.json", "trials": 3}}
    first, created = repo.import_champion("ref-1", "reference composite-F2", spec, champ)
    assert created and first.reference == {"source": "composite-F2.json", "trials": 3}
    assert repo.get_run("ref-1").status == SUCCEEDED and repo.artefact("c" * 64) == '{"doc": 2}'
    again, created = repo.import_champion("ref-1", "reference composite-F2", spec, champ)
    assert not created and again == first and repo.champions()[1] == 1
    assert repo.get_champion(first.id).reference == first.reference
    assert repo.claim_run("c", 30) is None  # a reference run is never worked on
    # a champion evolved here has no reference
    run = repo.create_run("a", SPEC, 8, 1000)
    repo.claim_run("c", 30)
    repo.commit_generation(run.id, "c", "allocation", 0, STATE, {}, {}, champion=champ)
    assert repo.champion_of(run.id, "allocation").reference is None


def test_cancel_and_finish(repo):
    queued = repo.create_run("q", SPEC, 8, 1000)
    assert repo.request_cancel(queued.id).status == CANCELLED
    run = repo.create_run("r", SPEC, 8, 1000)
    repo.claim_run("c", 30)
    assert repo.request_cancel(run.id).cancel_requested
    repo.finish_run(run.id, "c", SUCCEEDED)
    done = repo.get_run(run.id)
    assert done.status == SUCCEEDED and done.lease_owner is None


def test_connections_use_wal_and_the_pragmas(tmp_path):
    url = f"sqlite:///{tmp_path / 'p.sqlite'}"
    engine = make_engine(url)
    with engine.connect() as conn:
        assert conn.exec_driver_sql("PRAGMA journal_mode").scalar() == "wal"
        assert conn.exec_driver_sql("PRAGMA synchronous").scalar() == 1  # NORMAL
        assert conn.exec_driver_sql("PRAGMA foreign_keys").scalar() == 1
        assert conn.exec_driver_sql("PRAGMA busy_timeout").scalar() == 30000


def test_out_of_date_schema_refuses_and_names_the_upgrade_command(tmp_path):
    path = tmp_path / "old.sqlite"
    url = f"sqlite:///{path}"
    upgrade(url)
    con = sqlite3.connect(path)
    con.execute("UPDATE alembic_version SET version_num = '0000'")
    con.commit()
    con.close()
    with pytest.raises(SchemaOutOfDate, match="swarmevo db upgrade"):
        ensure_schema(make_engine(url), url)


def _evolve_stage(repo, run_id, owner, stage, key, generations=2, score=5.0):
    """A stage evolved under ``key``: marked, its generations committed, the last with its champion."""
    repo.mark_stage(run_id, owner, stage, key)
    for g in range(generations):
        champ = (
            NewChampion(
                stage,
                "composite",
                "F_ex",
                "F1",
                score,
                {"seeds": [1], "fitness": score},
                f"{run_id[:8]}{stage}".ljust(64, "0")[:64],
                '{"leaf": 1}',
            )
            if g == generations - 1
            else None
        )
        repo.commit_generation(
            run_id,
            owner,
            stage,
            g,
            STATE,
            {"best": float(g), "mean": 0.5, "evaluations": 4},
            {"generations_done": g + 1, "world_steps_done": 100 * (g + 1)},
            champion=champ,
        )


def test_a_finished_stage_is_found_by_its_key_and_copied_into_another_run_once(repo):
    key = "k" * 64
    source = repo.create_run("f1", {**SPEC, "fitness": "F1"}, 8, 1000)
    repo.claim_run("c", 30)
    repo.mark_stage(source.id, "c", "exploration", key)
    assert repo.cached_stage(key, exclude_run="other") is None  # begun is not finished
    _evolve_stage(repo, source.id, "c", "exploration", key)
    repo.finish_run(source.id, "c", SUCCEEDED)
    assert repo.cached_stage(key, exclude_run=source.id) is None  # a run never copies from itself
    assert repo.cached_stage("x" * 64, exclude_run="other") is None

    run = repo.create_run("f2", SPEC, 8, 1000)
    repo.claim_run("c2", 30)
    assert repo.cached_stage(key, exclude_run=run.id) == source.id
    with pytest.raises(LeaseLost):
        repo.adopt_stage(run.id, "not-the-owner", "exploration", key, source.id, 300)
    assert repo.adopt_stage(run.id, "c2", "exploration", key, source.id, 300)
    assert not repo.adopt_stage(run.id, "c2", "exploration", key, source.id, 300)  # once
    assert repo.stage_sources(run.id) == {"exploration": source.id} and repo.stage_sources(source.id) == {}
    copied, original = repo.generations(run.id), repo.generations(source.id)
    assert [(g.stage, g.index, g.state, g.metrics) for g in copied] == [
        (g.stage, g.index, g.state, g.metrics) for g in original
    ]
    mine, theirs = repo.champion_of(run.id, "exploration"), repo.champion_of(source.id, "exploration")
    assert (mine.artefact_sha256, mine.heldout, mine.heldout_fitness) == (
        theirs.artefact_sha256,
        theirs.heldout,
        theirs.heldout_fitness,
    )
    assert mine.final_fitness == "F2" and theirs.final_fitness == "F1"  # each run's own arm
    after = repo.get_run(run.id)
    # the generations count as progress; the world steps were the source's, so they leave the total
    assert (after.generations_done, after.world_steps_done, after.world_steps_total) == (2, 0, 700)
    # a run that has begun the stage evolves it itself
    third = repo.create_run("f2b", SPEC, 8, 1000)
    repo.claim_run("c3", 30)
    repo.commit_generation(third.id, "c3", "exploration", 0, STATE, {}, {})
    assert not repo.adopt_stage(third.id, "c3", "exploration", key, source.id, 300)
    # a source without the stage's champion gives nothing
    assert not repo.adopt_stage(third.id, "c3", "decomposition", key, source.id, 300)
    assert repo.stage_sources(third.id) == {}


def test_the_cache_hands_out_an_evolved_stage_before_a_copy_of_it(repo, clock):
    key = "q" * 64
    first = repo.create_run("a", SPEC, 8, 1000)
    repo.claim_run("c", 30)
    _evolve_stage(repo, first.id, "c", "exploration", key)
    repo.finish_run(first.id, "c", SUCCEEDED)
    copy_run = repo.create_run("b", SPEC, 8, 1000)
    repo.claim_run("c", 30)
    clock.advance(-3600)  # the copy's champion is the older: only "evolved first" puts the original ahead
    assert repo.adopt_stage(copy_run.id, "c", "exploration", key, first.id, 0)
    repo.finish_run(copy_run.id, "c", SUCCEEDED)
    third = repo.create_run("c", SPEC, 8, 1000)
    assert repo.cached_stage(key, exclude_run=third.id) == first.id
    assert repo.cached_stage(key, exclude_run=first.id) == copy_run.id  # a copy serves when it is all there is


def test_a_stage_begun_under_one_key_and_resumed_under_another_is_never_handed_out(repo):
    run = repo.create_run("a", SPEC, 8, 1000)
    repo.claim_run("c", 30)
    repo.mark_stage(run.id, "c", "exploration", "1" * 64)
    repo.commit_generation(run.id, "c", "exploration", 0, STATE, {}, {})
    repo.mark_stage(run.id, "c", "exploration", "2" * 64)  # resumed by other code
    repo.commit_generation(
        run.id,
        "c",
        "exploration",
        1,
        STATE,
        {},
        {},
        champion=NewChampion("exploration", "composite", "F_ex", "F2", 1.0, {}, "e" * 64, "{}"),
    )
    assert repo.cached_stage("1" * 64, exclude_run="x") is None and repo.cached_stage("2" * 64, exclude_run="x") is None
    repo.mark_stage(run.id, "c", "decomposition", "3" * 64)
    repo.mark_stage(run.id, "c", "decomposition", "3" * 64)  # the same key again changes nothing
    repo.commit_generation(
        run.id,
        "c",
        "decomposition",
        0,
        STATE,
        {},
        {},
        champion=NewChampion("decomposition", "composite", "F_de", "F2", 1.0, {}, "d" * 64, "{}"),
    )
    assert repo.cached_stage("3" * 64, exclude_run="x") == run.id


# --- analyses ------------------------------------------------------------------------------------------
ANALYSIS = {"champions": [{"name": "a", "sha256": "f" * 64}], "grid": {"robots": [10, 30]}}


def test_an_analysis_is_created_claimed_recorded_cell_by_cell_and_finished(repo, clock):
    a = repo.create_analysis("grid", ANALYSIS, {"f" * 64: '{"doc": 1}'}, cells_total=2, world_steps_total=400)
    assert a.status == QUEUED and repo.get_analysis(a.id) == a and repo.artefact("f" * 64) == '{"doc": 1}'
    assert repo.list_analyses() == ([a], 1)
    mine = repo.claim_analysis("p1", 10.0)
    assert mine.id == a.id and mine.status == RUNNING and mine.lease_owner == "p1"
    assert repo.claim_analysis("p2", 10.0) is None and repo.claim_analysis("p2", 10.0, a.id) is None
    first = repo.record_analysis_cell(a.id, "p1", 0, "robots=10", [{"resources_collected": 3}], 1.5, 200)
    again = repo.record_analysis_cell(a.id, "p1", 0, "robots=10", [{"resources_collected": 99}], 9.0, 200)
    assert again == first and first.seq == 0  # a retried commit keeps the first
    repo.record_analysis_cell(a.id, "p1", 0, "robots=30", [{"resources_collected": 5}], 1.0, 200)
    now = repo.get_analysis(a.id)
    assert (now.cells_done, now.world_steps_done) == (2, 400)
    assert [c.condition for c in repo.analysis_cells(a.id)] == ["robots=10", "robots=30"]
    assert [c.seq for c in repo.analysis_cells(a.id, after=0)] == [1]
    repo.finish_analysis(a.id, "p1", SUCCEEDED, summary={"table": []})
    done = repo.get_analysis(a.id)
    assert done.status == SUCCEEDED and done.summary == {"table": []} and done.lease_owner is None
    with pytest.raises(NotFound):
        repo.get_analysis("nope")


def test_an_analysis_whose_lease_expired_is_taken_over_and_the_old_owner_cannot_write(repo, clock):
    a = repo.create_analysis("grid", ANALYSIS, {}, 1, 100)
    repo.claim_analysis("p1", 0.3)
    assert repo.renew_analysis_lease(a.id, "p1", 0.3) and not repo.renew_analysis_lease(a.id, "p2", 0.3)
    clock.advance(0.4)
    assert repo.claim_analysis("p2", 10.0, a.id).lease_owner == "p2"
    with pytest.raises(LeaseLost):
        repo.record_analysis_cell(a.id, "p1", 0, "x", [], 0.0, 100)
    with pytest.raises(LeaseLost):
        repo.finish_analysis(a.id, "p1", SUCCEEDED)
    assert repo.get_analysis(a.id).cells_done == 0


def test_an_analysis_is_cancelled_at_once_when_queued_and_on_request_when_running(repo):
    queued = repo.create_analysis("q", ANALYSIS, {}, 1, 100)
    assert repo.request_analysis_cancel(queued.id).status == CANCELLED
    running = repo.create_analysis("r", ANALYSIS, {}, 1, 100)
    repo.claim_analysis("p1", 10.0)
    asked = repo.request_analysis_cancel(running.id)
    assert asked.status == RUNNING and asked.cancel_requested
    assert [x.id for x in repo.list_analyses(status=CANCELLED)[0]] == [queued.id]
    again = repo.requeue_analysis(queued.id)  # a folder's rerun goes on with it
    assert again.status == QUEUED and not again.cancel_requested and again.reason is None
    assert repo.requeue_analysis(running.id).status == RUNNING  # only an ended one is queued again


def test_concurrent_submissions_and_claims_never_lose_or_share_a_run(repo):
    """100 runs submitted from 10 threads at once, then claimed by 4 claimers at once: every run is
    stored, and each is claimed by exactly one of them (PostgreSQL: FOR UPDATE SKIP LOCKED)."""
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(10) as pool:
        made = list(pool.map(lambda i: repo.create_run(f"r{i}", SPEC, 1, 10).id, range(100)))
    assert repo.list_runs(limit=500)[1] == 100

    def claimer(name):
        got = []
        while (run := repo.claim_run(name, 60.0)) is not None:
            got.append(run.id)
        return got

    with ThreadPoolExecutor(4) as pool:
        claims = list(pool.map(claimer, ["c1", "c2", "c3", "c4"]))
    taken = [rid for got in claims for rid in got]
    assert sorted(taken) == sorted(made)  # each once


def test_the_change_token_moves_with_every_commit_of_any_connection(repo):
    """The read cache's premise (api/read_cache.py): the token stays while nothing is committed, and moves
    when this repository or another connection commits, whether it is read in a thread or on a loop."""
    import asyncio

    if isinstance(repo, MemoryRepository):
        assert repo.change_token() is None and asyncio.run(repo.change_token_async()) is None
        return

    async def on_a_loop(between=None):  # the loop's own token, before and after ``between``
        before = await repo.change_token_async()
        if between is not None:
            between()
        return before, await repo.change_token_async()

    first = repo.change_token()
    assert first is not None and repo.change_token() == first  # nothing committed
    assert repo.get_run(repo.create_run("a", SPEC, 8, 1000).id).name == "a"
    second = repo.change_token()
    assert second != first
    other = SqlRepository(make_engine(repo.engine.url.render_as_string(hide_password=False)))
    try:
        other.list_runs()  # another connection's read moves nothing
        assert repo.change_token() == second
        before, after = asyncio.run(on_a_loop(other.list_runs))
        assert before == after
        other.create_run("b", SPEC, 8, 1000)  # its commit does
        third = repo.change_token()
        assert third != second
        before, after = asyncio.run(on_a_loop(lambda: other.create_run("c", SPEC, 8, 1000)))
        assert before != after
    finally:
        other.engine.dispose()

    # a new connection of the probe starts SQLite's counter again: its tokens are never an old one's
    repo._probe._discard()
    assert repo.change_token() not in (first, second, third)


@pytest.mark.postgres
def test_the_change_token_needs_no_privilege_on_postgresql(postgres):
    url = postgres()
    engine = make_engine(url)
    ensure_schema(engine, url)
    with engine.begin() as conn:
        conn.exec_driver_sql("CREATE ROLE plain LOGIN")
        conn.exec_driver_sql("GRANT SELECT ON ALL TABLES IN SCHEMA public TO plain")
    engine.dispose()
    plain = SqlRepository(make_engine(make_url(url).set(username="plain").render_as_string(hide_password=False)))
    try:
        token = plain.change_token()
        assert token and plain.change_token() == token and plain.list_runs() == ([], 0)
    finally:
        plain.engine.dispose()
