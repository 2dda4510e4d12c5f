"""The ``swarmevo`` command line (ARCHITECTURE.md, "Interfaces users touch").

Exit codes: 0 success, 2 bad input (a flag, a controller file), 1 anything unexpected.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from pathlib import Path

import services.loopback  # noqa: F401  (before anything imports ray)
from sqlalchemy.exc import SQLAlchemyError

from services.presets import OVERRIDES
from storage.records import StorageError
from worker.errors import SwarmEvoError
from worker.names import Experiment, FinalFitness, PresetName, Stage
from storage.records import RunStatus


def _non_negative(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {value}")
    return value


def _positive(text: str) -> int:
    value = _non_negative(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {value}")
    return value


MAX_EPISODE_STEPS = 1_000_000  # the presets' bound on an episode (services/presets.py)


def _episode_steps(text: str) -> int:
    value = _positive(text)
    if value > MAX_EPISODE_STEPS:
        raise argparse.ArgumentTypeError(f"expected at most {MAX_EPISODE_STEPS} steps, got {value}")
    return value


def _writable_file(text: str) -> Path:
    path = Path(text)
    if not path.parent.is_dir():
        raise argparse.ArgumentTypeError(f"the folder {path.parent} does not exist")
    if path.is_dir():
        raise argparse.ArgumentTypeError(f"{path} is a folder, not a file")
    return path


def _server(text: str) -> str:
    import httpx

    try:
        url = httpx.URL(text)
    except (httpx.InvalidURL, ValueError, TypeError) as exc:
        raise argparse.ArgumentTypeError(f"not a URL: {text!r} ({exc})") from None
    if url.scheme not in ("http", "https") or not url.host:
        raise argparse.ArgumentTypeError(f"expected http://HOST[:PORT] or https://…, got {text!r}")
    return text


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return value


def _add_controller_choice(p: argparse.ArgumentParser) -> None:
    which = p.add_mutually_exclusive_group(required=True)
    which.add_argument("--controller", type=Path, metavar="FILE", help="a controller artefact (SPEC §8)")
    which.add_argument("--scripted", action="store_true", help="the hand-written reference policy")
    p.add_argument("--seed", type=_non_negative, required=True, help="layout seed")
    p.add_argument("--steps", type=_episode_steps, help="episode length (default: 3000 for a sub-controller, else 6000)")


def build_parser(extend=None) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="swarmevo", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    if extend is not None:
        extend(sub, _positive)

    p = sub.add_parser("simulate", help="run one episode and print its metrics")
    _add_controller_choice(p)
    p.add_argument("--json", action="store_true", help="print the metrics as one JSON object")
    p.set_defaults(func=_cmd_simulate)

    p = sub.add_parser("replay", help="draw an episode top-down, like the paper's Fig. 7")
    _add_controller_choice(p)
    p.add_argument("--out", type=_writable_file, required=True, metavar="FILE.png|FILE.gif")
    p.add_argument("--every", type=_positive, default=25, help="record a frame every N steps (default 25)")
    p.set_defaults(func=_cmd_replay)

    p = sub.add_parser("evolve", help="evolve one experiment on this machine (no server), with a progress bar")
    p.add_argument("--experiment", required=True, choices=(Experiment.COMPOSITE, Experiment.SINGLE_A, Experiment.SINGLE_B))
    p.add_argument("--fitness", required=True, choices=(FinalFitness.F1, FinalFitness.F2))
    p.add_argument("--preset", required=True, choices=(PresetName.SMOKE, PresetName.SMALL, PresetName.PAPER))
    p.add_argument("--seed", type=_non_negative, required=True)
    p.add_argument("--out", type=Path, required=True, metavar="DIR")
    p.add_argument("--workers", type=_positive, default=os.cpu_count() or 1,
                   help="1: in this process; more: a local Ray with that many workers (default: all CPUs); "
                        "with RAY_ADDRESS set, the cluster there")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help=f"override a preset value ({', '.join(OVERRIDES)}; e.g. strategy=cma); repeatable")
    p.set_defaults(func=_cmd_evolve)

    def client_parser(name: str, text: str) -> argparse.ArgumentParser:
        p = sub.add_parser(name, help=text)
        p.add_argument("--server", type=_server, default=os.environ.get("SWARMEVO_SERVER", "http://127.0.0.1:8000"),
                       help="the api's URL (env SWARMEVO_SERVER)")
        p.add_argument("--token", default=os.environ.get("SWARMEVO_API_TOKEN"), help="bearer token (env SWARMEVO_API_TOKEN)")
        p.add_argument("--json", action="store_true")
        return p

    p = client_parser("submit", "queue a run on a server")
    p.add_argument("--experiment", required=True, choices=(Experiment.COMPOSITE, Experiment.SINGLE_A, Experiment.SINGLE_B))
    p.add_argument("--fitness", required=True, choices=(FinalFitness.F1, FinalFitness.F2))
    p.add_argument("--preset", default=PresetName.SMOKE, choices=(PresetName.SMOKE, PresetName.SMALL, PresetName.PAPER))
    p.add_argument("--seed", type=_non_negative, default=0)
    p.add_argument("--name")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    p.set_defaults(func=_cmd_submit)
    p = client_parser("status", "one run's progress")
    p.add_argument("run_id")
    p.set_defaults(func=_cmd_status)
    p = client_parser("runs", "list runs")
    p.add_argument("--status", choices=(RunStatus.QUEUED, RunStatus.RUNNING, RunStatus.SUCCEEDED, RunStatus.FAILED, RunStatus.CANCELLED))
    p.set_defaults(func=_cmd_runs)
    p = client_parser("champions", "stored champions, best held-out fitness first")
    p.add_argument("--experiment", choices=(Experiment.COMPOSITE, Experiment.SINGLE_A, Experiment.SINGLE_B))
    p.add_argument("--fitness", choices=(FinalFitness.F1, FinalFitness.F2))
    p.add_argument("--task", choices=(Stage.EXPLORATION, Stage.DECOMPOSITION, Stage.TRANSPORTATION, Stage.ALLOCATION, Stage.SINGLE_A,
                                      Stage.SINGLE_B))
    p.set_defaults(func=_cmd_champions)
    p = client_parser("download", "save a champion's controller artefact")
    p.add_argument("champion_id", type=_positive)
    p.add_argument("--out", type=Path, required=True)
    p.set_defaults(func=_cmd_download)

    p = sub.add_parser("db", help="database maintenance")
    db = p.add_subparsers(dest="db", required=True)
    u = db.add_parser("upgrade", help="migrate the database schema to this version of swarmevo")
    u.add_argument("--database-url")
    u.set_defaults(func=_cmd_db_upgrade)

    p = sub.add_parser("coordinator", help="claim and run queued evolution runs from the database")
    p.add_argument("--database-url")
    p.add_argument("--workers", type=_positive, help="local Ray workers (ignored when RAY_ADDRESS is set); "
                   "1 without RAY_ADDRESS evaluates in this process")
    p.add_argument("--lease-seconds", type=float)
    p.add_argument("--max-runs", type=_positive)
    p.add_argument("--exit-when-idle", action="store_true", help="stop once no run is left to claim")
    p.set_defaults(func=_cmd_coordinator)

    p = sub.add_parser("experiment", help="the paper's experiments")
    ex = p.add_subparsers(dest="experiment_name", required=True)
    c = ex.add_parser("paper-comparison", help="the six arms of Fig. 5 (or the F2 ones), resumable, with a report")
    c.add_argument("--preset", required=True, choices=(PresetName.SMOKE, PresetName.SMALL, PresetName.PAPER))
    c.add_argument("--trials", type=_positive, default=1)
    c.add_argument("--out", type=Path, required=True)
    c.add_argument("--workers", type=_positive, default=os.cpu_count() or 1)
    c.add_argument("--fitness", choices=(FinalFitness.F1, FinalFitness.F2, "both"), default="both", help="which arms (default: all six)")
    c.add_argument("--report-layouts", type=_positive, default=20, help="layouts of the report's evaluation")
    c.add_argument("--report-steps", type=_positive, default=6000, help="episode length of the report's evaluation")
    c.add_argument("--arms", type=lambda v: tuple(x for x in v.split(",") if x), metavar="ARM[,ARM]",
                   help="only these arms, e.g. composite-F2 (default: every arm of --fitness)")
    c.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="override a preset value for every arm, as for evolve (e.g. collision_weight=0.0333); "
                        "a folder keeps the settings it was started with")
    c.add_argument("--step-us", type=_positive_float, metavar="µS",
                   help="µs per world step for the paper preset's cost (default: measured during the report; "
                        "give `swarmevo bench sim`'s figure from a quiet machine)")
    c.set_defaults(func=_cmd_comparison)

    p = sub.add_parser("bench", help="benchmarks")
    bench = p.add_subparsers(dest="bench", required=True)
    b = bench.add_parser("sim", help="µs per world step against bare Space.step")
    b.add_argument("--json", action="store_true")
    b.add_argument("--repetitions", type=_positive, default=5)
    b.add_argument("--steps", type=_positive, default=3000)
    b.add_argument("--robots", type=_positive, default=30, help="swarm size in the same arena (default 30)")
    b.set_defaults(func=_cmd_bench_sim)
    b = bench.add_parser("granularity", help="simulated efficiency of the task cut at cluster scale (λ, workers)")
    b.add_argument("--json", action="store_true")
    b.add_argument("--sampled", type=_positive, default=16, help="episodes timed for the spread (default 16)")
    b.set_defaults(func=_cmd_bench_granularity)
    b = bench.add_parser("evolve", help="evaluations per second, local and on Ray; dispatch efficiency; ES cost")
    b.add_argument("--json", action="store_true")
    b.add_argument("--workers", type=_positive, default=os.cpu_count() or 1)
    b.set_defaults(func=_cmd_bench_evolve)
    return parser


def _parse_overrides(items: list[str]) -> dict:
    out: dict = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name:
            raise SwarmEvoError(f"--set expects NAME=VALUE, got {item!r}")
        out[name] = json.loads(value) if value in ("true", "false") else _int_or_text(value)
    return out


def _int_or_text(value: str):
    for kind in (int, float):
        try:
            return kind(value)
        except ValueError:
            pass
    return value


def _cmd_evolve(args: argparse.Namespace) -> int:
    from services.evolve import evolve
    from services.experiment import ExperimentSpec

    spec = ExperimentSpec.make(args.experiment, args.fitness, args.preset, args.seed, _parse_overrides(args.set))
    summary = evolve(spec, args.out, args.workers)
    for name, champion in summary["champions"].items():
        h = champion["heldout"]
        print(f"{name:<15} held-out fitness {h['fitness']:10.3f}  collected {h['resources_collected']:.2f}  "
              f"unpacked {h['packages_unpacked']:.2f}  -> {args.out / champion['file']}")
    print(f"{summary['world_steps']:,} world steps in {summary['wall_seconds']:.1f} s; history, plots and "
          f"champions in {args.out}")
    return 0


def _episode(args: argparse.Namespace, record_every: int):
    from services.simulation import EpisodeRequest, simulate

    request = EpisodeRequest(seed=args.seed, steps=args.steps, controller=None if args.scripted else args.controller,
                             record_every=record_every)
    return simulate(request)


def _cmd_simulate(args: argparse.Namespace) -> int:
    result, _ = _episode(args, 0)
    metrics = result.as_dict()
    if args.json:
        print(json.dumps(metrics))
    else:
        width = max(map(len, metrics))
        for key, value in metrics.items():
            print(f"{key:<{width}}  {value:.4f}" if isinstance(value, float) else f"{key:<{width}}  {value}")
    return 0


def _cmd_replay(args: argparse.Namespace) -> int:
    from worker.render import save

    if args.out.suffix.lower() not in (".png", ".gif"):
        raise SwarmEvoError(f"--out must end in .png or .gif, got {args.out.name!r}")
    result, trajectory = _episode(args, args.every)
    save(trajectory, args.out)
    print(f"wrote {args.out} ({len(trajectory.frames)} frames; collected {result.resources_collected}, "
          f"unpacked {result.packages_unpacked})")
    return 0


def _cmd_bench_sim(args: argparse.Namespace) -> int:
    from worker.bench import bench_sim

    report = bench_sim(repetitions=args.repetitions, steps=args.steps, robots=args.robots)
    if args.json:
        print(json.dumps(report))
    else:
        print(f"{report['robots']} robots")
        print(f"full step  {report['us_per_step_median']:8.1f} µs (median of {args.repetitions})")
        print(f"Space.step {report['us_space_step_median']:8.1f} µs")
        print(f"ratio      {report['ratio']:8.2f}")
        for part, us in report["us_parts_median"].items():
            print(f"  {part:24s} {us:8.1f} µs")
    return 0


def _cmd_bench_granularity(args: argparse.Namespace) -> int:
    from services.granularity import efficiency_table, measured_durations

    per_step = measured_durations(args.sampled)
    rows = efficiency_table(per_step)
    spread = {"us_per_step_mean": round(float(per_step.mean()) * 1e6, 2),
              "cv": round(float(per_step.std() / per_step.mean()), 3)}
    if args.json:
        print(json.dumps({"benchmark": "granularity", "episode_steps": 3000, "measured": spread, "rows": rows}))
        return 0
    print(f"episodes of 3000 steps at {spread['us_per_step_mean']} µs/step (spread cv {spread['cv']})")
    print(f"{'λ':>5} {'E':>2} {'workers':>8} {'per candidate':>14} {'chosen cut':>28} {'tasks':>6} {'efficiency':>10}")
    for r in rows:
        print(f"{r['lam']:>5} {r['episodes']:>2} {r['workers']:>8} {r['one_task_per_candidate']:>14} "
              f"{r['chosen']:>28} {r['tasks']:>6} {r['chosen_efficiency']:>10}")
    return 0


def _cmd_bench_evolve(args: argparse.Namespace) -> int:
    from services.bench_evolve import bench_evolve

    report = bench_evolve(args.workers)
    if args.json:
        print(json.dumps(report))
    else:
        for key, value in report.items():
            print(f"{key:<32} {value}")
    return 0


def _client(args):
    from services.client import Client

    return Client(args.server, args.token)


def _show(args, obj, line: str) -> None:
    print(json.dumps(obj) if args.json else line)


def _run_line(r: dict) -> str:
    best = "-" if r["best_fitness"] is None else f"{r['best_fitness']:.3f}"
    return (f"{r['id']}  {r['status']:<9} {r['experiment']:<9} {r['fitness']} {r['preset']:<5} seed {r['seed']:<4} "
            f"{r['stage'] or '-':<14} gen {r['generation']}/{r['generations_total']}  best {best}")


def _cmd_submit(args) -> int:
    body = {"experiment": args.experiment, "fitness": args.fitness, "preset": args.preset, "seed": args.seed,
            "overrides": _parse_overrides(args.set)}
    if args.name:
        body["name"] = args.name
    run = _client(args).submit(body)
    _show(args, run, f"queued run {run['id']}")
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
    page = _client(args).champions(experiment=args.experiment, fitness=args.fitness, task=args.task)
    lines = [f"{c['id']:>5}  {c['experiment']:<9} {c['fitness']} {c['task']:<14} held-out {c['heldout_fitness']:10.3f}  "
             f"collected {c['heldout'].get('resources_collected', 0):.2f}  run {c['run_id']}" for c in page["data"]]
    _show(args, page, "\n".join(lines) or "no champions")
    return 0


def _cmd_download(args) -> int:
    art = _client(args).download(args.champion_id, args.out)
    _show(args, {"file": str(args.out), "task": art.task}, f"wrote {args.out} ({art.kind} {art.task})")
    return 0


def _cmd_comparison(args) -> int:
    import logging

    from services.comparison import run_comparison

    logging.basicConfig(level=logging.WARNING)
    fitness = (FinalFitness.F1, FinalFitness.F2) if args.fitness == "both" else (args.fitness,)
    run_comparison(args.preset, args.trials, args.out, args.workers, fitness, log=lambda m: print(m, flush=True),
                   report_layouts=args.report_layouts, report_steps=args.report_steps, arms=args.arms,
                   overrides=_parse_overrides(args.set), step_us=args.step_us)
    return 0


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

    from services.runtime import build_coordinator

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
    except SQLAlchemyError as exc:
        print(f"swarmevo {args.command}: error: the database: {getattr(exc, 'orig', None) or exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
