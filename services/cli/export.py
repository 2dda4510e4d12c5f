"""``swarmevo export RUN``: a run's generations, champions and held-out episodes as tables, from a run
folder (or a comparison's folder) on this machine or from a run id on a server."""

from __future__ import annotations

import os
import re
from pathlib import Path

from services.cli.arguments import add_server_arguments

FOLDER_DATABASES = ("run.db", "comparison.db")
"""What a folder's database is called: ``evolve --out``'s and ``experiment paper-comparison --out``'s."""
RUN_ID = re.compile(r"[0-9a-fA-F-]{8,36}")
"""What a run id looks like (a UUID, or its first characters), as opposed to a mistyped folder name."""


def register(sub) -> None:
    from services.run.export import FORMATS

    p = sub.add_parser(
        "export",
        help="a run's generations, champions and per-episode held-out metrics as CSV, Parquet or JSON tables",
    )
    p.add_argument(
        "run",
        metavar="RUN",
        help="a run folder (evolve --out, or a comparison's folder: all its runs), a database file, "
        "or a run id on --server",
    )
    p.add_argument("--format", choices=FORMATS, default="csv", help="default csv")
    p.add_argument(
        "--out", type=Path, required=True, metavar="DIR", help="writes runs, generations, champions, heldout_episodes"
    )
    p.add_argument("--force", action="store_true", help="replace tables DIR already holds (by default refused)")
    add_server_arguments(p, ", for a run id")
    p.set_defaults(func=_cmd_export)


def _database(path: Path) -> Path:
    from worker.errors import ConfigError

    if path.is_file():
        return path
    found = [path / name for name in FOLDER_DATABASES if (path / name).is_file()]
    if not found:
        raise ConfigError(
            "RUN",
            f"{path} is a folder without a run's database ({' or '.join(FOLDER_DATABASES)}: "
            "what evolve --out and experiment paper-comparison --out keep)",
        )
    return found[0]


def _cmd_export(args) -> int:
    from services.run import export
    from worker.errors import ConfigError

    given = Path(args.run)
    if given.exists():
        from storage.door import open_repository

        database = _database(given)
        if database.stat().st_size == 0:
            raise ConfigError("RUN", f"{database} is an empty file, not a run's database")
        # read only: neither a schema made in a stray file nor a write-ahead log left beside a run's database
        repo = open_repository(f"sqlite:///{database.resolve()}", create_if_empty=False)
        try:
            tables = export.from_repository(repo)
        finally:
            repo.close()
        source = str(database)
    elif os.sep in args.run or not RUN_ID.fullmatch(args.run):
        raise ConfigError("RUN", f"{args.run} is neither a folder or database file here nor a run id")
    else:
        from services.client import Client

        tables = export.from_service(Client(args.server, args.token), args.run)
        source = f"run {args.run} on {args.server}"
    paths = export.write(tables, args.out, args.format, force=args.force)
    counts = ", ".join(f"{len(getattr(tables, n))} {n}" for n in tables.names())
    print(f"exported {source}: {counts}")
    for p in paths:
        print(f"  {p}")
    return 0
