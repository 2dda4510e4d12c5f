"""The ``swarmevo`` console script: the services CLI plus the two commands that start the HTTP service."""

from __future__ import annotations

import argparse
import sys

from services import cli as services_cli


def _add_server_commands(sub, positive) -> None:
    for name, text in (
        ("serve", "the api, a coordinator and a local Ray in one process (the embedded default)"),
        ("api", "the HTTP api alone (a coordinator runs elsewhere)"),
    ):
        p = sub.add_parser(name, help=text)
        p.add_argument("--database-url")
        p.add_argument("--host")
        p.add_argument("--port", type=positive)
        if name == "serve":
            p.add_argument("--workers", type=positive)
            p.add_argument("--demo", action="store_true", help="queue a demo run at start-up")
        p.set_defaults(func=_cmd_serve, with_coordinator=name == "serve")


def _cmd_serve(args: argparse.Namespace) -> int:
    import logging

    from api.server import run_api
    from services.settings import settings_from

    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(levelname)s %(message)s")
    logging.getLogger("alembic").setLevel(logging.WARNING)  # its plugin set-up is no news to a user
    settings = settings_from(
        database_url=args.database_url, host=args.host, port=args.port, workers=getattr(args, "workers", None)
    )
    run_api(settings, with_coordinator=args.with_coordinator, demo=getattr(args, "demo", False))
    return 0


def main(argv: list[str] | None = None) -> int:
    return services_cli.main(argv, extend=_add_server_commands)


if __name__ == "__main__":
    sys.exit(main())
