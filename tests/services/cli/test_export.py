"""``swarmevo export`` of a run folder: the four tables in each format, read back as a user reads them
(csv, pyarrow, json), and the same numbers as the folder's own files. Through the api:
tests/e2e/test_client_cli.py."""

import csv
import json
import math

import pyarrow.parquet as pq
import pytest

from services.cli import main

TABLES = ("runs", "generations", "champions", "heldout_episodes")


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory):
    out = tmp_path_factory.mktemp("export") / "run"
    args = ["evolve", "--experiment", "composite", "--fitness", "F2", "--preset", "smoke", "--seed", "2"]
    assert main([*args, "--out", str(out), "--workers", "1"]) == 0
    return out


def _csv(path):
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def test_every_format_holds_the_same_tables(run_folder, tmp_path, capsys):
    for fmt in ("csv", "parquet", "json"):
        assert main(["export", str(run_folder), "--format", fmt, "--out", str(tmp_path / fmt)]) == 0
    assert "1 runs, 8 generations, 4 champions, 8 heldout_episodes" in capsys.readouterr().out
    for table in TABLES:
        as_json = json.loads((tmp_path / "json" / f"{table}.json").read_text())
        as_parquet = pq.read_table(tmp_path / "parquet" / f"{table}.parquet").to_pylist()
        as_csv = _csv(tmp_path / "csv" / f"{table}.csv")
        assert as_json == as_parquet, table
        assert [{k: "" if v is None else str(v) for k, v in row.items()} for row in as_json] == as_csv, table


def test_the_tables_are_the_runs_own_numbers(run_folder, tmp_path):
    assert main(["export", str(run_folder), "--format", "json", "--out", str(tmp_path)]) == 0
    t = {name: json.loads((tmp_path / f"{name}.json").read_text()) for name in TABLES}
    summary = json.loads((run_folder / "summary.json").read_text())
    (run,) = t["runs"]
    assert run["run_id"] == summary["run_id"] and run["status"] == "SUCCEEDED" and run["seed"] == 2
    assert run["generations_done"] == run["generations_total"] == len(t["generations"])
    history = [json.loads(line) for line in (run_folder / "history.jsonl").read_text().splitlines()]
    assert [(g["stage"], g["generation"], g["best"]) for g in t["generations"]] == [
        (h["stage"], h["generation"], h["best"]) for h in history
    ]
    for champion in t["champions"]:
        heldout = summary["champions"][champion["task"]]["heldout"]
        assert champion["heldout_fitness"] == heldout["fitness"]
        assert champion["heldout_resources_collected"] == heldout["resources_collected"]
        episodes = [e for e in t["heldout_episodes"] if e["champion_id"] == champion["champion_id"]]
        assert [e["seed"] for e in episodes] == heldout["seeds"]
        assert [e["fitness"] for e in episodes] == heldout["episode_fitness"]
        assert math.isclose(sum(e["fitness"] for e in episodes) / len(episodes), heldout["fitness"])


def test_nothing_is_overwritten_and_bad_sources_are_named(run_folder, tmp_path, capsys):
    out = tmp_path / "tables"
    assert main(["export", str(run_folder), "--out", str(out)]) == 0
    (out / "runs.csv").write_text("mine")
    capsys.readouterr()
    assert main(["export", str(run_folder), "--out", str(out)]) == 2
    assert "already holds runs.csv, generations.csv" in capsys.readouterr().err
    assert (out / "runs.csv").read_text() == "mine"
    assert main(["export", str(run_folder), "--out", str(out), "--force"]) == 0
    assert (out / "runs.csv").read_text().startswith("run_id,")
    assert main(["export", str(tmp_path), "--out", str(tmp_path / "x")]) == 2
    assert "is a folder without a run's database (run.db or comparison.db" in capsys.readouterr().err
    for missing in (str(tmp_path / "gone" / "run"), "c3"):  # a path, a mistyped folder name: never a run id
        assert main(["export", missing, "--out", str(tmp_path / "x")]) == 2
        assert "is neither a folder or database file here nor a run id" in capsys.readouterr().err
    empty = tmp_path / "empty.db"
    empty.touch()
    assert main(["export", str(empty), "--out", str(tmp_path / "x")]) == 2
    assert "is an empty file, not a run's database" in capsys.readouterr().err and empty.stat().st_size == 0
    not_a_db = tmp_path / "notes.db"
    not_a_db.write_text("not a database")
    assert main(["export", str(not_a_db), "--out", str(tmp_path / "x")]) == 2
    assert str(not_a_db) in capsys.readouterr().err and not (tmp_path / "x").exists()
