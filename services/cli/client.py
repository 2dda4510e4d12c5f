"""Commands that talk to a running server over HTTP: submit, status, runs, champions, download."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from services.cli import service
from services.cli.arguments import add_server_arguments, non_negative, parse_overrides, positive
from storage.records import STATUSES
from worker.names import EXPERIMENTS, FINAL_FITNESS, PRESET_NAMES, STAGES


def register(sub) -> None:
    def client_parser(name: str, text: str) -> argparse.ArgumentParser:
        p = sub.add_parser(name, help=text)
        add_server_arguments(p)
        p.add_argument("--json", action="store_true")
        return p

    p = client_parser("submit", "queue a run on a server")
    p.add_argument(
        "document",
        nargs="?",
        type=Path,
        metavar="FILE",
        help="an experiment document (YAML or JSON); --preset and --seed then default to its own",
    )
    p.add_argument("--experiment", choices=EXPERIMENTS, help="a built-in arm (without FILE)")
    p.add_argument("--fitness", choices=FINAL_FITNESS, help="the built-in arm's final fitness (without FILE)")
    p.add_argument("--preset", choices=PRESET_NAMES, help="default: the document's, or smoke")
    p.add_argument("--seed", type=non_negative, help="default: the document's, or 0")
    p.add_argument("--name")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    p.set_defaults(func=_cmd_submit)
    p = client_parser("status", "one run's progress")
    p.add_argument("run_id")
    p.set_defaults(func=_cmd_status)
    p = client_parser("runs", "list runs")
    p.add_argument("--status", choices=STATUSES)
    p.set_defaults(func=_cmd_runs)
    p = client_parser("champions", "stored champions, best held-out fitness first")
    p.add_argument("--experiment", choices=EXPERIMENTS)
    p.add_argument("--fitness", choices=FINAL_FITNESS)
    p.add_argument("--task", choices=STAGES)
    p.add_argument("--run", metavar="RUN_ID", help="only the champions of this run")
    p.set_defaults(func=_cmd_champions)
    service.add_champions_import(p.add_subparsers(dest="action", metavar="{import}"))
    p = client_parser("download", "save a champion's controller artefact")
    p.add_argument("champion_id", type=positive)
    p.add_argument("--out", type=Path, required=True)
    p.set_defaults(func=_cmd_download)


def _client(args):
    from services.client import Client

    return Client(args.server, args.token)


def _show(args, obj, line: str) -> None:
    print(json.dumps(obj) if args.json else line)


def _run_line(r: dict) -> str:
    best = "-" if r["best_fitness"] is None else f"{r['best_fitness']:.3f}"
    return (
        f"{r['id']}  {r['name'][:24]:<24} {r['status']:<9} {r['experiment']:<9} {r['fitness']} {r['preset']:<5} "
        f"seed {r['seed']:<4} {r['stage'] or '-':<14} gen {r['generation']}/{r['generations_total']}  best {best}"
    )


def _cmd_submit(args) -> int:
    from services.run.documents.parse import load_source
    from worker.errors import ConfigError

    body: dict = {"overrides": parse_overrides(args.set)}
    if args.document is not None:
        if args.experiment is not None or args.fitness is not None:
            raise ConfigError(
                "--experiment",
                "a document names its experiment and fitness itself; give FILE or --experiment and --fitness, not both",
            )
        body["document"] = load_source(args.document)
    elif args.experiment is None or args.fitness is None:
        raise ConfigError(
            "--experiment" if args.experiment is None else "--fitness",
            "is required without an experiment document (FILE)",
        )
    else:
        body.update(experiment=args.experiment, fitness=args.fitness)
    body.update({k: getattr(args, k) for k in ("preset", "seed") if getattr(args, k) is not None})
    if args.name:
        body["name"] = args.name
    run = _client(args).submit(body)
    _show(args, run, f"queued run {run['id']} ({run['name']})")
    return 0


def _cmd_status(args) -> int:
    r = _client(args).run(args.run_id)
    _show(args, r, _run_line(r))
    return 0


def _cmd_runs(args) -> int:
    page = _client(args).runs(status=args.status)
    _show(args, page, "\n".join(_run_line(r) for r in page["data"]) or "no runs")
    return 0


def _cmd_champions(args) -> int:
    page = _client(args).champions(experiment=args.experiment, fitness=args.fitness, task=args.task, run_id=args.run)
    lines = [
        f"{c['id']:>5}  {c['experiment']:<9} {c['fitness']} {c['task']:<14} held-out {c['heldout_fitness']:10.3f}  "
        f"collected {c['heldout'].get('resources_collected', 0):.2f}  run {c['run_id']}"
        for c in page["data"]
    ]
    _show(args, page, "\n".join(lines) or "no champions")
    return 0


def _cmd_download(args) -> int:
    art = _client(args).download(args.champion_id, args.out)
    _show(args, {"file": str(args.out), "task": art.task}, f"wrote {args.out} ({art.kind} {art.task})")
    return 0
