"""Analyses (services/analysis): the grid's conditions and their worlds, and a run of cells that gives the
same table in process and on Ray, and after a crash in the middle."""

import math
from pathlib import Path

import pytest

from services.analysis.folder import analyze_in_folder, folder_analysis
from services.analysis.grid import Condition, Grid
from services.analysis.runner import run_analysis
from services.analysis.spec import AnalysisSpec, Champion
from services.analysis.stats import interval, paired, t_quantile
from services.run.evaluators import LocalEvaluator, RayEvaluator
from storage.memory import MemoryRepository
from storage.records import CANCELLED, RUNNING, SUCCEEDED
from tests.helpers import Clock, CrashAfter, sqlite_repository
from worker.controllers.artefact import load
from worker.errors import ConfigError
from worker.sim.config import WorldConfig

ROOT = Path(__file__).resolve().parents[3]
CHAMPIONS = ROOT / "docs" / "results" / "small" / "champions"
RECORD = "record_analysis_cell"


def _champions(*names: str) -> tuple[Champion, ...]:
    return tuple(Champion(n, load(CHAMPIONS / f"{n}.json").to_json()) for n in names)


def _spec(**grid) -> AnalysisSpec:
    grid = {"robots": (10, 30), "failures": (0, 4), "sensor_noise": (0.0, 0.1), **grid}
    return AnalysisSpec(_champions("composite-F2", "single-a-F2"), Grid(**grid), layouts=2, steps=60)


def test_a_grid_is_the_cross_product_with_each_champions_own_condition_first():
    spec = _spec()
    cells = spec.cells
    assert len(cells) == 2 * 8
    assert [c.condition for c in cells[:8]][0] == Condition(30)  # the paper's world: 30 robots, nothing off
    assert len({c.condition.key for c in cells[:8]}) == 8
    failed = next(c for c in cells if c.condition == Condition(10, 4, 0.1))
    w = failed.world
    assert (w.n_robots, w.failures, w.sensor_noise, w.arena_width) == (10, 4, 0.1, 60.0)
    scaled = AnalysisSpec(_champions("composite-F2"), Grid(robots=(60,), arena="scaled"), 2, steps=60)
    big = next(c for c in scaled.cells if c.condition.robots == 60).world
    assert big.n_resources == 20 and big.arena_width == pytest.approx(60 * math.sqrt(2))
    assert scaled.cell_steps(scaled.cells[1]) == 2 * 60 * 2  # a step of 60 robots counts as two of 30


@pytest.mark.parametrize(
    "grid, field, message",
    [
        ({"robots": (0,)}, "robots", "integers in 1..1000"),
        ({"failures": ()}, "failures", "one or more"),
        ({"sensor_noise": (-0.1,)}, "sensor_noise", "σ in [0, 10.0]"),
        ({"robots": (10, 10)}, "robots", "names a value twice"),
        ({"arena": "huge"}, "arena", "must be one of"),
        ({"robots": tuple(range(1, 101)), "failures": tuple(range(11))}, "grid", "more than an analysis may"),
    ],
)
def test_a_bad_grid_is_refused_naming_its_field(grid, field, message):
    with pytest.raises(ConfigError) as err:
        Grid(**grid)
    assert err.value.field == field and message in err.value.message


def test_a_condition_no_world_can_hold_is_refused_before_anything_runs():
    with pytest.raises(ConfigError, match="condition robots=10 failures=20.*20 robots cannot fail in a swarm of 10"):
        _ = _spec(failures=(0, 20)).cells
    with pytest.raises(ConfigError, match="label"):
        AnalysisSpec((Champion("a b", _champions("composite-F2")[0].document),), Grid())
    with pytest.raises(ConfigError, match="champions"):
        AnalysisSpec((Champion("x", '{"format": 1}'),), Grid())


def test_intervals_are_students_t():
    assert t_quantile(0.975, 19) == pytest.approx(2.093024, abs=1e-5)
    assert t_quantile(0.975, 4) == pytest.approx(2.776445, abs=1e-5)
    i = interval([1.0, 2.0, 3.0, 4.0, 5.0])
    assert i["mean"] == 3.0 and (i["low"], i["high"]) == pytest.approx((3 - 1.963243, 3 + 1.963243), abs=1e-5)
    assert paired([3.0, 5.0], [1.0, 1.0])["mean"] == 3.0
    assert interval([7.0])["low"] is None


def _rows(summary):
    return [{k: v for k, v in r.items() if k != "seconds"} for r in summary["rows"]]


def test_the_table_is_the_same_in_process_on_ray_and_after_a_crash(tmp_path, local_ray):
    spec = _spec()
    local = MemoryRepository()
    a = local.create_analysis("a", spec.stored(), spec.artefact_documents(), len(spec.cells), spec.world_steps())
    local.claim_analysis("one", 30.0)
    done = run_analysis(local, a.id, "one", LocalEvaluator())
    assert done.status == SUCCEEDED and done.cells_done == 16 and done.world_steps_done == spec.world_steps()
    reference = done.summary
    assert reference["rows"][0]["own"] and reference["rows"][0]["resources_collected"]["versus_own"]["mean"] == 0.0
    assert len(reference["rows"][0]["resources_collected"]["per_layout"]) == 2

    local_ray(2)
    clock = Clock()
    repo = sqlite_repository(f"sqlite:///{tmp_path / 'analysis.db'}", clock)
    b = folder_analysis(repo, spec, tmp_path, "b")
    repo.claim_analysis("first", 30.0, b.id)
    crashed = run_analysis(CrashAfter(repo, 5, RECORD), b.id, "first", RayEvaluator(2))
    assert crashed.status == RUNNING and crashed.cells_done == 5  # its lease stays until it expires
    assert repo.claim_analysis("second", 30.0, b.id) is None
    clock.advance(31)
    assert repo.claim_analysis("second", 30.0, b.id).lease_owner == "second"
    again = run_analysis(repo, b.id, "second", RayEvaluator(2))
    assert again.status == SUCCEEDED and again.cells_done == 16
    assert _rows(again.summary) == _rows(reference)
    # every episode's accounting, not only what 60 steps collect (little): coverage, collisions, ΣD_ir, fitness
    cells = {(c.champion, c.condition): c.episodes for c in local.analysis_cells(a.id)}
    assert {(c.champion, c.condition): c.episodes for c in repo.analysis_cells(b.id)} == cells
    assert len({e["collisions"] for eps in cells.values() for e in eps}) > 4


def test_a_cancel_ends_an_analysis_and_the_folder_refuses_another_grid(tmp_path):
    spec = _spec()
    repo = MemoryRepository()
    a = repo.create_analysis("a", spec.stored(), spec.artefact_documents(), len(spec.cells), spec.world_steps())
    repo.claim_analysis("one", 30.0)
    repo.request_analysis_cancel(a.id)
    assert run_analysis(repo, a.id, "one", LocalEvaluator()).status == CANCELLED

    summary = analyze_in_folder(
        AnalysisSpec(_champions("composite-F2"), Grid(robots=(10, 30)), 2, steps=40),
        tmp_path,
        LocalEvaluator,
        log=lambda m: None,
    )
    assert [r["condition"]["robots"] for r in summary["rows"]] == [30, 10]
    for name in ("analysis.json", "README.md", "robots.png"):
        assert (tmp_path / name).is_file()
    assert "| composite-F2 (own) | 30 |" in (tmp_path / "README.md").read_text()
    with pytest.raises(ConfigError, match="holds another analysis"):
        analyze_in_folder(
            AnalysisSpec(_champions("composite-F2"), Grid(robots=(10, 20)), 2, steps=40),
            tmp_path,
            LocalEvaluator,
            log=lambda m: None,
        )
    # the same command again rewrites the report from the database, evaluating nothing
    again = analyze_in_folder(
        AnalysisSpec(_champions("composite-F2"), Grid(robots=(10, 30)), 2, steps=40),
        tmp_path,
        _never,
        log=lambda m: None,
    )
    assert _rows(again) == _rows(summary)


def _never():
    raise AssertionError("a finished analysis evaluates nothing")


def test_the_base_world_is_the_champions_own():
    doc = load(CHAMPIONS / "composite-F2.json")
    doc.provenance["world"] = {"n_robots": 20}
    spec = AnalysisSpec((Champion("twenty", doc.to_json()),), Grid(failures=(0, 2)), 2, steps=40)
    assert [c.condition.robots for c in spec.cells] == [20, 20]
    assert spec.cells[0].world == WorldConfig(n_robots=20)


def test_conditions_whose_keys_collide_or_whose_failures_never_happen_are_refused():
    with pytest.raises(ConfigError, match="agree to 6 significant digits"):
        Grid(sensor_noise=(0.1234567, 0.1234568))
    with pytest.raises(ConfigError, match="past the episode's 50 steps") as err:
        AnalysisSpec(_champions("composite-F2"), Grid(failures=(0, 3), failure_step=100), 2, steps=50)
    assert err.value.field == "grid.failure_step"
    with pytest.raises(ConfigError, match="condition robots=2 .*2 robots at the density of 30") as err:
        _ = AnalysisSpec(_champions("composite-F2"), Grid(robots=(2,), arena="scaled"), 2, steps=50).cells
    assert err.value.field == "grid"


def test_a_folder_whose_analysis_failed_goes_on_with_its_recorded_cells(tmp_path):
    from services.analysis.folder import open_folder

    spec = AnalysisSpec(_champions("composite-F2"), Grid(robots=(10, 30)), 2, steps=40)
    repo = open_folder(tmp_path)
    a = folder_analysis(repo, spec, tmp_path, "x")
    repo.claim_analysis("dead", 30.0)
    run_analysis(CrashAfter(repo, 1, RECORD), a.id, "dead", LocalEvaluator())
    repo.finish_analysis(a.id, "dead", "FAILED", "a worker's node went away")
    summary = analyze_in_folder(spec, tmp_path, LocalEvaluator, log=lambda m: None)
    done = repo.get_analysis(a.id)
    assert done.status == SUCCEEDED and len(summary["rows"]) == 2 and done.cells_done == 2
    assert [c.seq for c in repo.analysis_cells(a.id)] == [0, 1]  # the first cell was kept, not evaluated again


def test_the_first_champion_is_set_against_the_others_on_the_same_layouts():
    spec = _spec()
    repo = MemoryRepository()
    a = repo.create_analysis("a", spec.stored(), spec.artefact_documents(), len(spec.cells), spec.world_steps())
    repo.claim_analysis("one", 30.0)
    summary = run_analysis(repo, a.id, "one", LocalEvaluator()).summary
    versus = summary["versus"]
    assert len(versus) == 8 and {v["against"] for v in versus} == {"single-a-F2"}
    rows = {(r["champion"], r["key"]): r for r in summary["rows"]}
    for v in versus:
        mine, theirs = rows[("composite-F2", v["key"])], rows[("single-a-F2", v["key"])]
        diff = [
            x - y
            for x, y in zip(mine["resources_collected"]["per_layout"], theirs["resources_collected"]["per_layout"])
        ]
        assert v["resources_collected"]["mean"] == pytest.approx(sum(diff) / len(diff))
