"""Commands that keep the service's database and run its coordinator: db upgrade, coordinator, and
champions import (under the client's champions)."""

from __future__ import annotations

import argparse
from pathlib import Path

from services.cli.arguments import positive
from storage.door import shown_url


def register(sub) -> None:
    p = sub.add_parser("db", help="database maintenance")
    db = p.add_subparsers(dest="db", required=True)
    u = db.add_parser("upgrade", help="migrate the database schema to this version of swarmevo")
    u.add_argument("--database-url")
    u.set_defaults(func=_cmd_db_upgrade)
    c = db.add_parser(
        "copy",
        help="copy a whole database (runs, generations with their ES state, candidates, "
        "champions, artefacts, analyses) into an empty one: SQLite to PostgreSQL and back",
        description="Copies every row, then checks each table's row count and content hash in the "
        "destination before committing. Refuses a destination that is not empty and a source that "
        "a coordinator is writing (a run RUNNING under a live lease). The source is only read.",
    )
    c.add_argument("source", metavar="SRC", help="database URL, or the path of a SQLite file")
    c.add_argument(
        "destination",
        metavar="DST",
        help="database URL (e.g. postgresql://user@host/db), or the path of a SQLite file to create",
    )
    c.set_defaults(func=_cmd_db_copy)

    p = sub.add_parser("coordinator", help="claim and run queued evolution runs from the database")
    p.add_argument("--database-url")
    p.add_argument(
        "--workers",
        type=positive,
        help="local Ray workers (ignored when RAY_ADDRESS is set); 1 without RAY_ADDRESS evaluates in this process",
    )
    p.add_argument("--lease-seconds", type=float)
    p.add_argument("--max-runs", type=positive)
    p.add_argument("--exit-when-idle", action="store_true", help="stop once no run is left to claim")
    p.add_argument(
        "--no-stage-cache",
        action="store_true",
        help="evolve every stage, even one another run in the database has evolved with the same "
        "plan, seed and inputs (SWARMEVO_STAGE_CACHE=false)",
    )
    p.set_defaults(func=_cmd_coordinator)


def _cmd_db_upgrade(args: argparse.Namespace) -> int:
    from services.settings import settings_from
    from storage.door import upgrade_database

    settings = settings_from(database_url=args.database_url)
    revision = upgrade_database(settings.database_url)
    print(f"{shown_url(settings.database_url)} is at schema revision {revision}")
    return 0


def _cmd_db_copy(args: argparse.Namespace) -> int:
    from storage.door import copy_database, database_url

    report = copy_database(database_url(args.source), database_url(args.destination))
    print(
        f"copied {report.rows} rows of {len(report.tables)} tables from {report.source} to {report.destination} "
        f"(schema {report.revision}); every table's row count and SHA-256 match:"
    )
    for t in report.tables:
        print(f"  {t.table:<16} {t.rows:>9}  {t.sha256}")
    return 0


def add_champions_import(actions) -> None:
    """``swarmevo champions import``: a database command under the client's ``champions`` (which lists them)."""
    i = actions.add_parser(
        "import",
        help="import controller artefacts into a database as reference champions (importing one again changes nothing)",
    )
    i.add_argument("files", nargs="*", type=Path, metavar="FILE", help="controller artefacts (SPEC §8)")
    i.add_argument(
        "--shipped",
        action="store_true",
        help="the paper comparison's shipped champions (docs/results/small/champions/)",
    )
    i.add_argument("--database-url")
    i.set_defaults(func=_cmd_champions_import)


def _cmd_champions_import(args: argparse.Namespace) -> int:
    from services.run.references import SHIPPED, import_champions, shipped_files
    from services.run.runtime import open_repository
    from services.settings import settings_from
    from worker.errors import ConfigError

    files = list(args.files) + (shipped_files() if args.shipped else [])
    if not files:
        raise ConfigError(
            "files",
            "name at least one artefact, or --shipped"
            + ("" if SHIPPED.is_dir() else f" (which needs a checkout with {SHIPPED})"),
        )
    repo = open_repository(settings_from(database_url=args.database_url))
    for done in import_champions(repo, files):
        c = done.champion
        print(
            f"{done.path}: champion {c.id} ({c.experiment} {c.final_fitness}, held-out fitness "
            f"{c.heldout_fitness:.1f}){'' if done.created else ', already there'}"
        )
    return 0


def _cmd_coordinator(args: argparse.Namespace) -> int:
    import logging

    from services.run.runtime import build_coordinator

    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(levelname)s %(message)s")
    coordinator = build_coordinator(
        database_url=args.database_url,
        workers=args.workers,
        lease_seconds=args.lease_seconds,
        max_runs=args.max_runs,
        stage_cache=False if args.no_stage_cache else None,
    )
    assert coordinator.settings is not None  # build_coordinator gives it
    print(f"coordinator {coordinator.owner} on {shown_url(coordinator.settings.database_url)}", flush=True)
    try:
        coordinator.serve(exit_when_idle=args.exit_when_idle)
        coordinator.join()
    except KeyboardInterrupt:
        coordinator.stop.set()
    return 0
