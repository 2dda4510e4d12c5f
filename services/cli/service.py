"""Commands that keep the service's database and run its coordinator: db upgrade, coordinator."""

from __future__ import annotations

import argparse

from sqlalchemy.exc import SQLAlchemyError

from services.cli.arguments import positive
from storage.records import StorageError


def register(sub) -> None:
    p = sub.add_parser("db", help="database maintenance")
    db = p.add_subparsers(dest="db", required=True)
    u = db.add_parser("upgrade", help="migrate the database schema to this version of swarmevo")
    u.add_argument("--database-url")
    u.set_defaults(func=_cmd_db_upgrade)

    p = sub.add_parser("coordinator", help="claim and run queued evolution runs from the database")
    p.add_argument("--database-url")
    p.add_argument("--workers", type=positive, help="local Ray workers (ignored when RAY_ADDRESS is set); "
                   "1 without RAY_ADDRESS evaluates in this process")
    p.add_argument("--lease-seconds", type=float)
    p.add_argument("--max-runs", type=positive)
    p.add_argument("--exit-when-idle", action="store_true", help="stop once no run is left to claim")
    p.set_defaults(func=_cmd_coordinator)


def _cmd_db_upgrade(args: argparse.Namespace) -> int:
    from services.settings import settings_from
    from storage.engine import upgrade

    settings = settings_from(database_url=args.database_url)
    try:
        revision = upgrade(settings.database_url)
    except SQLAlchemyError as exc:
        raise StorageError(f"cannot upgrade {settings.database_url}: {getattr(exc, 'orig', None) or exc}") from None
    print(f"{settings.database_url} is at schema revision {revision}")
    return 0



def _cmd_coordinator(args: argparse.Namespace) -> int:
    import logging

    from services.run.runtime import build_coordinator

    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(levelname)s %(message)s")
    coordinator = build_coordinator(database_url=args.database_url, workers=args.workers,
                                    lease_seconds=args.lease_seconds, max_runs=args.max_runs)
    print(f"coordinator {coordinator.owner} on {coordinator.settings.database_url}", flush=True)
    try:
        coordinator.serve(exit_when_idle=args.exit_when_idle)
        coordinator.join()
    except KeyboardInterrupt:
        coordinator.stop.set()
    return 0
