"""Snapshots of a running comparison's database, small enough to commit, from which it resumes.

    python -m services.experiments.paper_comparison.snapshot FOLDER [FOLDER ...]

Each FOLDER/comparison.db is copied with SQLite's online backup (a consistent point in time, while the
comparison goes on writing) to FOLDER/comparison.snapshot.db, and the copy drops the candidates' rows
(every offspring's genome and episodes: most of the file) and is vacuumed. What resuming needs stays: the
runs, every committed generation with its ES state, the stages' champions. A generation that was in flight
is evaluated again from its ES state, with the same result (every draw is keyed by stage and generation).
``docs/results/small/v3/tune.sh`` restores a snapshot when the folder has no database.
"""

from __future__ import annotations

import sqlite3
import sys
from pathlib import Path

SNAPSHOT = "comparison.snapshot.db"


def snapshot(folder: Path) -> Path:
    source = folder / "comparison.db"
    if not source.is_file():
        raise SystemExit(f"{folder}: no comparison.db to snapshot")
    out = folder / SNAPSHOT
    tmp = folder / f".{SNAPSHOT}.tmp"
    tmp.unlink(missing_ok=True)
    src = sqlite3.connect(source.resolve().as_uri() + "?mode=ro", uri=True, timeout=60)
    dst = sqlite3.connect(tmp)
    try:
        src.backup(dst)
        dst.execute("DELETE FROM candidates")
        dst.commit()
        dst.execute("PRAGMA journal_mode=DELETE")  # one self-contained file, no -wal beside it
        dst.execute("VACUUM")
        check = dst.execute("PRAGMA integrity_check").fetchone()[0]
        if check != "ok":
            raise SystemExit(f"{folder}: the snapshot failed its integrity check ({check})")
    finally:
        dst.close()
        src.close()
    tmp.replace(out)
    return out


if __name__ == "__main__":
    for arg in sys.argv[1:]:
        path = snapshot(Path(arg))
        print(f"{path}: {path.stat().st_size / 2**20:.1f} MiB")
