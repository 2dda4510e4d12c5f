"""Snapshots of a running comparison's database, small enough to commit, from which it resumes.

    python -m services.experiments.paper_comparison.snapshot FOLDER [FOLDER ...]

Each FOLDER/comparison.db is copied with SQLite's online backup (a consistent point in time, while the
comparison goes on writing) to FOLDER/comparison.snapshot.db, and the copy drops the candidates' rows
(every offspring's genome and episodes: most of the file) and is vacuumed. What resuming needs stays: the
runs, every committed generation with its ES state, the stages' champions. A generation that was in flight
is evaluated again from its ES state, with the same result (every draw is keyed by stage and generation).
``docs/results/small/v3/tune.sh`` restores a snapshot when the folder has no database.

``--lean`` also empties the ES state of every generation but each stage's last (the only one a resume
reads; every generation's metrics stay, and the champions): a finished comparison of the small preset
shrinks from about 2 MB a run to a few dozen KB, which keeps ``docs/results`` small.

    python -m services.experiments.paper_comparison.snapshot [--lean] [--in-place] FOLDER [FOLDER ...]

``--in-place`` replaces FOLDER/comparison.db itself (for a folder whose database is committed and no
comparison runs on it).
"""

from __future__ import annotations

import sqlite3
from pathlib import Path

SNAPSHOT = "comparison.snapshot.db"


LAST_STATES = (
    "UPDATE generations SET state = x'' WHERE (run_id, stage, \"index\") NOT IN "
    '(SELECT run_id, stage, MAX("index") FROM generations GROUP BY run_id, stage)'
)


def snapshot(folder: Path, lean: bool = False, in_place: bool = False) -> Path:
    source = folder / "comparison.db"
    if not source.is_file():
        raise SystemExit(f"{folder}: no comparison.db to snapshot")
    out = source if in_place else folder / SNAPSHOT
    tmp = folder / f".{SNAPSHOT}.tmp"
    tmp.unlink(missing_ok=True)
    src = sqlite3.connect(source.resolve().as_uri() + "?mode=ro", uri=True, timeout=60)
    dst = sqlite3.connect(tmp)
    try:
        src.backup(dst)
        dst.execute("DELETE FROM candidates")
        if lean:
            dst.execute(LAST_STATES)
        dst.commit()
        dst.execute("PRAGMA journal_mode=DELETE")  # one self-contained file, no -wal beside it
        dst.execute("VACUUM")
        check = dst.execute("PRAGMA integrity_check").fetchone()[0]
        if check != "ok":
            raise SystemExit(f"{folder}: the snapshot failed its integrity check ({check})")
    finally:
        dst.close()
        src.close()
    if in_place:  # the old file's WAL must not be replayed into the new one
        for suffix in ("-wal", "-shm"):
            (folder / f"comparison.db{suffix}").unlink(missing_ok=True)
    tmp.replace(out)
    return out


if __name__ == "__main__":
    import argparse

    p = argparse.ArgumentParser(prog="python -m services.experiments.paper_comparison.snapshot")
    p.add_argument("--lean", action="store_true", help="keep only each stage's last ES state")
    p.add_argument("--in-place", action="store_true", help="replace FOLDER/comparison.db itself")
    p.add_argument("folders", nargs="+", type=Path, metavar="FOLDER")
    a = p.parse_args()
    for folder in a.folders:
        path = snapshot(folder, lean=a.lean, in_place=a.in_place)
        print(f"{path}: {path.stat().st_size / 2**20:.2f} MiB")
