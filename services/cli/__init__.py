"""The ``swarmevo`` command line (ARCHITECTURE.md, "Interfaces users touch").

One module per command group, each with ``register(subparsers)``; a new group is a module here and a line
in ``GROUPS``. Exit codes: 0 success, 2 bad input (a flag, a controller file), 1 anything unexpected.
"""

from __future__ import annotations

import argparse
import sys

import services.loopback  # noqa: F401  (before anything imports ray)
from services.cli import analysis, bench, client, cluster, experiments, export, local, presets, service
from services.cli.arguments import positive
from storage.records import StorageError
from worker.errors import SwarmEvoError
from worker.version import SWARMEVO_VERSION

GROUPS = (local, client, export, service, cluster, experiments, analysis, presets, bench)


def build_parser(extend=None) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="swarmevo", description="Distributed evolution of swarm controllers.")
    parser.add_argument("--version", action="version", version=f"swarmevo {SWARMEVO_VERSION}")
    sub = parser.add_subparsers(dest="command", required=True)
    if extend is not None:
        extend(sub, positive)
    for group in GROUPS:
        group.register(sub)
    return parser


def main(argv: list[str] | None = None, extend=None) -> int:
    """``extend(subparsers)`` adds commands from a layer above (api/cli.py adds serve and api)."""
    parser = build_parser(extend)
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (SwarmEvoError, StorageError, ValueError) as exc:
        print(f"swarmevo {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # a file or folder that cannot be read or written: say which, in one line
        where = f": {exc.filename}" if getattr(exc, "filename", None) else ""
        print(f"swarmevo {args.command}: error: {exc.strerror or exc}{where}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
