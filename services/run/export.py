"""``swarmevo export``: a run's numbers as four flat tables, the same from a run folder's database and from
the service's api, written as CSV, Parquet or JSON for pandas, R or a spreadsheet.

- ``runs``: one row a run (its settings and progress);
- ``generations``: one row a committed generation of a stage;
- ``champions``: one row a stage's champion, with its held-out means;
- ``heldout_episodes``: one row a held-out episode of a champion, with its seed, fitness and metrics.
"""

from __future__ import annotations

import csv
import json
import math
import os
from dataclasses import dataclass, fields
from datetime import UTC, datetime
from pathlib import Path

from storage.records import ChampionRecord, GenerationMetrics, RunRecord
from storage.repository import Repository
from worker.errors import ConfigError, SwarmEvoError

FORMATS = ("csv", "parquet", "json")
GENERATION_FIELDS = (
    "best",
    "mean",
    "median",
    "worst",
    "best_so_far",
    "sigma_mean",
    "evaluations",
    "failed",
    "seconds",
)
_HELDOUT_LISTS = ("seeds", "episode_fitness", "episodes")
"""The held-out record's per-episode parts: the episodes table has them, a champion's row its means."""


@dataclass(frozen=True)
class Tables:
    runs: list[dict]
    generations: list[dict]
    champions: list[dict]
    heldout_episodes: list[dict]

    def names(self) -> tuple[str, ...]:
        return tuple(f.name for f in fields(self))


def _iso(t: datetime | str | None) -> str | None:
    """A stored time (naive UTC) as the api writes it (RFC 3339, ``Z``); the api's own as it came."""
    if isinstance(t, datetime):
        return t.replace(tzinfo=UTC).isoformat().replace("+00:00", "Z")
    return t


def _number(v):
    return None if isinstance(v, float) and not math.isfinite(v) else v


def run_row(run: dict) -> dict:
    """``run``: the api's run object, or a stored run's fields under the same names (``_stored_run``)."""
    document = run.get("document")
    return {
        "run_id": run["id"],
        "name": run["name"],
        "status": run["status"],
        "reason": run.get("reason"),
        "experiment": run["experiment"],
        "fitness": run["fitness"],
        "preset": run["preset"],
        "seed": run["seed"],
        "overrides": json.dumps(run.get("overrides") or {}, sort_keys=True),
        "document": document.get("name") if isinstance(document, dict) else None,
        "generations_done": run["generation"],
        "generations_total": run["generations_total"],
        "world_steps_done": run["world_steps_done"],
        "world_steps_total": run["world_steps_total"],
    }


def generation_row(run_id: str, g: dict) -> dict:
    """``g``: the api's generation object (stage, index, seq, metrics, committed_at)."""
    return {
        "run_id": run_id,
        "seq": g["seq"],
        "stage": g["stage"],
        "generation": g["index"],
        **{k: _number(g.get(k)) for k in GENERATION_FIELDS},
        "committed_at": _iso(g.get("committed_at")),
    }


def champion_rows(c: dict) -> tuple[dict, list[dict]]:
    """``c``: the api's champion object; its row and its held-out episodes' rows."""
    heldout = c.get("heldout") or {}
    key = {"run_id": c["run_id"], "champion_id": c["id"], "task": c["task"]}
    means = {
        f"heldout_{k}": _number(v)
        for k, v in heldout.items()
        if k not in _HELDOUT_LISTS and k != "fitness" and isinstance(v, int | float)
    }
    episodes = heldout.get("episodes") or []
    row = {
        **key,
        "experiment": c["experiment"],
        "final_fitness": c["fitness"],
        "fitness_function": c["fitness_function"],
        "heldout_fitness": _number(heldout.get("fitness")),  # the record itself: the api's column is never null
        "heldout_episodes": len(episodes),
        **means,
    }
    rows = [
        {**key, "episode": i, **{k: _number(v) for k, v in e.items() if isinstance(v, int | float | str)}}
        for i, e in enumerate(episodes)
    ]
    return row, rows


def tables(runs: list[dict], generations: dict[str, list[dict]], champions: list[dict]) -> Tables:
    order = {r["id"]: i for i, r in enumerate(runs)}
    champs, episodes = [], []
    for c in sorted(champions, key=lambda c: (order[c["run_id"]], c["id"])):  # as stored, run by run
        row, rows = champion_rows(c)
        champs.append(row)
        episodes += rows
    return Tables(
        [run_row(r) for r in runs],
        [generation_row(r["id"], g) for r in runs for g in generations[r["id"]]],
        champs,
        episodes,
    )


# -- from a database ---------------------------------------------------------------------------------------
def _stored_run(r: RunRecord) -> dict:
    s = r.spec if isinstance(r.spec, dict) else {}
    return {
        "id": r.id,
        "name": r.name,
        "status": r.status,
        "reason": r.reason,
        "experiment": s.get("experiment"),
        "fitness": s.get("fitness"),
        "preset": s.get("preset"),
        "seed": s.get("seed"),
        "overrides": s.get("overrides") or {},
        "document": s.get("document"),
        "generation": r.generations_done,
        "generations_total": r.generations_total,
        "world_steps_done": r.world_steps_done,
        "world_steps_total": r.world_steps_total,
    }


def _stored_generation(g: GenerationMetrics) -> dict:
    return {**g.metrics, "stage": g.stage, "index": g.index, "seq": g.seq, "committed_at": g.committed_at}


def _stored_champion(c: ChampionRecord) -> dict:
    return {
        "id": c.id,
        "run_id": c.run_id,
        "task": c.stage,
        "experiment": c.experiment,
        "fitness": c.final_fitness,
        "fitness_function": c.fitness_function,
        "heldout_fitness": c.heldout_fitness,
        "heldout": c.heldout,
    }


def _all(page, size: int = 1000) -> list:
    out, offset = [], 0
    while True:
        rows = page(offset, size)
        out += rows
        if len(rows) < size:
            return out
        offset += size


def from_repository(repo: Repository) -> Tables:
    """Every run of a database (a run folder's one run, or a comparison's arms × trials)."""
    runs = _all(lambda offset, size: repo.list_runs(limit=size, offset=offset)[0])
    runs.sort(key=lambda r: (r.created_at, r.id))
    generations = {}
    champions = []
    for r in runs:
        rows: list[GenerationMetrics] = []
        while page := repo.generation_metrics(r.id, after=rows[-1].seq if rows else -1, limit=5000):
            rows += page
        generations[r.id] = [_stored_generation(g) for g in rows]
        champions += _all(lambda offset, size, r=r: repo.champions(run_id=r.id, limit=size, offset=offset)[0])
    return tables([_stored_run(r) for r in runs], generations, [_stored_champion(c) for c in champions])


# -- from the service -------------------------------------------------------------------------------------
def from_service(client, run_id: str) -> Tables:
    """One run of a server, through its api (``client``: services.client.Client)."""
    run = client.run(run_id)
    rows: list[dict] = []
    while page := client.generations(run_id, after=rows[-1]["seq"] if rows else -1, limit=5000)["data"]:
        rows += page
    champions = _all(lambda offset, size: client.champions(run_id=run_id, limit=size, offset=offset)["data"], 500)
    return tables([run], {run_id: rows}, champions)


# -- writing -----------------------------------------------------------------------------------------------
def _columns(rows: list[dict]) -> list[str]:
    """Every key of every row, in the order first met (a document's runs may have metrics others lack)."""
    seen: dict[str, None] = {}
    for row in rows:
        seen.update(dict.fromkeys(row))
    return list(seen)


def outputs(t: Tables, out: Path, fmt: str) -> list[Path]:
    return [out / f"{name}.{fmt}" for name in t.names()]


def write(t: Tables, out: Path, fmt: str, force: bool = False) -> list[Path]:
    """The four tables as ``out/<table>.<fmt>``; files already there are refused unless ``force``."""
    if fmt not in FORMATS:
        raise ConfigError("--format", f"expected one of {', '.join(FORMATS)}, got {fmt!r}")
    writer = {"csv": _write_csv, "parquet": _write_parquet, "json": _write_json}[fmt]
    paths = outputs(t, out, fmt)
    there = [p.name for p in paths if p.exists()]
    if there and not force:
        raise ConfigError("--out", f"{out} already holds {', '.join(there)}; give --force to replace them")
    if fmt == "parquet":
        _pyarrow()  # before any file is written
    out.mkdir(parents=True, exist_ok=True)
    temporary = [path.with_name(f".{path.name}.tmp") for path in paths]
    try:  # every table written first, then all put in place: a failure leaves the old tables, not a mix
        for name, tmp in zip(t.names(), temporary, strict=True):
            writer(getattr(t, name), tmp)
        for tmp, path in zip(temporary, paths, strict=True):
            os.replace(tmp, path)
    finally:
        for tmp in temporary:
            tmp.unlink(missing_ok=True)
    return paths


def _write_csv(rows: list[dict], path: Path) -> None:
    with path.open("w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=_columns(rows))
        w.writeheader()
        w.writerows(rows)


def _write_json(rows: list[dict], path: Path) -> None:
    path.write_text(json.dumps(rows, indent=1, allow_nan=False) + "\n", encoding="utf-8")


def _pyarrow():
    try:
        import pyarrow
        import pyarrow.parquet
    except ImportError:
        raise SwarmEvoError(
            "--format parquet needs pyarrow, which this installation lacks: pip install 'swarmevo[parquet]'"
        ) from None
    return pyarrow, pyarrow.parquet


def _write_parquet(rows: list[dict], path: Path) -> None:
    pa, pq = _pyarrow()
    columns = _columns(rows)
    table = pa.Table.from_pylist([{c: row.get(c) for c in columns} for row in rows], schema=None)
    if not columns:  # an empty table still has a file
        table = pa.table({})
    pq.write_table(table, path)
