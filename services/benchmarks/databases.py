"""The databases a benchmark runs on: a temporary SQLite file by default, or the URLs given; each must be
empty (the benchmark fills it) or hold the service's data already (``bench api`` only reads)."""

from __future__ import annotations

import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path

from storage.door import copy_database, database_url, open_repository, shown_url, upgrade_database
from worker.names import PresetName

ROOT = Path(__file__).resolve().parents[2]
COMMITTED = ROOT / "docs" / "results" / PresetName.SMALL / "runs-f2" / "comparison.db"
"""The small preset's comparison, 9 finished runs and 18 champions: the data ``bench api`` reads."""


@contextmanager
def databases(urls: list[str]):
    """Yields ``(label, url)`` for each database: the URLs as given (a path is a SQLite file), or one
    temporary SQLite file, removed afterwards."""
    with tempfile.TemporaryDirectory(prefix="swarmevo-bench-") as tmp:
        given = [database_url(u) for u in urls] or [f"sqlite:///{Path(tmp) / 'bench.db'}"]
        labels = [backend_label(u) for u in given]
        yield [
            (f"{label} {i + 1}" if labels.count(label) > 1 else label, u)
            for i, (label, u) in enumerate(zip(labels, given))
        ]


def backend_label(url: str) -> str:
    return "postgresql" if url.startswith("postgresql") else "sqlite"


def is_empty(url: str) -> bool:
    repo = open_repository(url)
    try:
        return repo.list_runs(limit=1)[1] == 0 and repo.champions(limit=1)[1] == 0
    finally:
        repo.engine.dispose()


def seed_with_comparison(url: str) -> None:
    """Fill the empty database at ``url`` with the committed comparison (through ``db copy``)."""
    if not COMMITTED.is_file():
        raise FileNotFoundError(
            f"{shown_url(url)} is empty and {COMMITTED} is not here to fill it (it ships "
            "with a checkout): give a database that holds runs"
        )
    with tempfile.TemporaryDirectory(prefix="swarmevo-seed-") as tmp:
        source = Path(tmp) / "comparison.db"
        shutil.copyfile(COMMITTED, source)
        upgrade_database(f"sqlite:///{source}")  # it was written at an earlier schema
        copy_database(f"sqlite:///{source}", url)
