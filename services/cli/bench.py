"""Benchmarks: bench sim, bench scaling, bench granularity, bench evolve."""

from __future__ import annotations

import argparse
import json
import os

from services.cli.arguments import positive


def register(sub) -> None:
    p = sub.add_parser("bench", help="benchmarks")
    bench = p.add_subparsers(dest="bench", required=True)
    b = bench.add_parser("sim", help="µs per world step against bare Space.step")
    b.add_argument("--json", action="store_true")
    b.add_argument("--repetitions", type=positive, default=5)
    b.add_argument("--steps", type=positive, default=3000)
    b.add_argument("--robots", type=positive, default=30, help="swarm size (default 30)")
    b.add_argument(
        "--arena",
        choices=("same", "scaled"),
        default="same",
        help="same: the paper's arena for every swarm size; scaled: the arena and its objects grow "
        "with the swarm, at the paper's density (default same)",
    )
    b.set_defaults(func=_cmd_bench_sim)
    b = bench.add_parser("scaling", help="growth of the step with the swarm, sizes interleaved round by round")
    b.add_argument("--json", action="store_true")
    b.add_argument(
        "--robots",
        type=positive,
        nargs="+",
        default=[30, 300],
        help="swarm sizes, the first the reference (default 30 300)",
    )
    b.add_argument(
        "--arena",
        choices=("same", "scaled"),
        default="scaled",
        help="as for bench sim (default scaled: every robot the paper's neighbourhood)",
    )
    b.add_argument("--rounds", type=positive, default=5)
    b.add_argument("--steps", type=positive, default=3000)
    b.set_defaults(func=_cmd_bench_scaling)
    b = bench.add_parser("granularity", help="simulated efficiency of the task cut at cluster scale (λ, workers)")
    b.add_argument("--json", action="store_true")
    b.add_argument("--sampled", type=positive, default=16, help="episodes timed for the spread (default 16)")
    b.set_defaults(func=_cmd_bench_granularity)
    b = bench.add_parser("evolve", help="evaluations per second, local and on Ray; dispatch efficiency; ES cost")
    b.add_argument("--json", action="store_true")
    b.add_argument("--workers", type=positive, default=os.cpu_count() or 1)
    b.set_defaults(func=_cmd_bench_evolve)
    b = bench.add_parser("env", help="µs per PettingZoo env step against World.step (pip install swarmevo[env])")
    b.add_argument("--json", action="store_true")
    b.add_argument("--repetitions", type=positive, default=5)
    b.add_argument("--steps", type=positive, default=2000)
    b.set_defaults(func=_cmd_bench_env)
    b = bench.add_parser(
        "storage",
        help="ms per write of a generation (μ 60 × 883 genes, λ 400) and per read query, on each database side by side",
    )
    b.add_argument("--json", action="store_true")
    b.add_argument(
        "--database-url",
        action="append",
        default=[],
        metavar="URL",
        help="an empty database to write into, given once per database (a URL, or a SQLite file's "
        "path); default: a temporary SQLite file",
    )
    b.add_argument("--generations", type=positive, default=10)
    b.add_argument("--lam", type=positive, default=400, help="candidates per generation (default 400)")
    b.set_defaults(func=_cmd_bench_storage)
    b = bench.add_parser(
        "api",
        help="requests a second and p50/p99 latency of a real api server under "
        "concurrent clients, on each database side by side",
    )
    b.add_argument("--json", action="store_true")
    b.add_argument(
        "--database-url",
        action="append",
        default=[],
        metavar="URL",
        help="the database the server reads, given once per database; an empty one is filled with "
        "the committed small-preset comparison; default: a temporary SQLite file",
    )
    b.add_argument("--connections", type=positive, default=16)
    b.add_argument("--seconds", type=float, default=5.0, help="per route and round (default 5)")
    b.add_argument("--rounds", type=positive, default=3)
    b.add_argument(
        "--route",
        action="append",
        default=[],
        metavar="PATH",
        help="a GET path to drive, given once per path (default: /api/v1/health, /names, /runs, /champions)",
    )
    b.set_defaults(func=_cmd_bench_api)


def _cmd_bench_sim(args: argparse.Namespace) -> int:
    from worker.bench import bench_sim

    report = bench_sim(repetitions=args.repetitions, steps=args.steps, robots=args.robots, arena=args.arena)
    if args.json:
        print(json.dumps(report))
    else:
        print(f"{report['robots']} robots, arena {report['arena']}")
        print(f"full step  {report['us_per_step_median']:8.1f} µs (median of {args.repetitions})")
        print(f"Space.step {report['us_space_step_median']:8.1f} µs")
        print(f"ratio      {report['ratio']:8.2f}")
        for part, us in report["us_parts_median"].items():
            print(f"  {part:24s} {us:8.1f} µs")
    return 0


def _cmd_bench_scaling(args: argparse.Namespace) -> int:
    from worker.bench import bench_scaling

    report = bench_scaling(tuple(args.robots), args.arena, args.rounds, args.steps)
    if args.json:
        print(json.dumps(report))
        return 0
    first = args.robots[0]
    print(f"arena {args.arena}, {args.rounds} rounds of {args.steps} steps, sizes interleaved")
    print(f"{'robots':>7} {'µs/step':>9} {'min':>9} {'× ' + str(first):>9} {'Space.step ×':>13}")
    for row in report["sizes"]:
        print(
            f"{row['robots']:>7} {row['us_per_step_median']:>9.1f} {row['us_per_step_min']:>9.1f} "
            f"{row['growth_median']:>9.2f} {row['space_step_growth_median']:>13.2f}"
        )
    print(f"each part's growth (µs per step at {report['sizes'][-1]['robots']} robots):")
    last = report["sizes"][-1]
    for part, g in last["parts_growth_median"].items():
        print(f"  {part:24s} {g:6.2f}×  {last['us_parts_median'][part]:8.1f} µs")
    return 0


def _cmd_bench_granularity(args: argparse.Namespace) -> int:
    from services.run.granularity import efficiency_table, measured_durations

    per_step = measured_durations(args.sampled)
    rows = efficiency_table(per_step)
    spread = {
        "us_per_step_mean": round(float(per_step.mean()) * 1e6, 2),
        "cv": round(float(per_step.std() / per_step.mean()), 3),
    }
    if args.json:
        print(json.dumps({"benchmark": "granularity", "episode_steps": 3000, "measured": spread, "rows": rows}))
        return 0
    print(f"episodes of 3000 steps at {spread['us_per_step_mean']} µs/step (spread cv {spread['cv']})")
    print(f"{'λ':>5} {'E':>2} {'workers':>8} {'per candidate':>14} {'chosen cut':>28} {'tasks':>6} {'efficiency':>10}")
    for r in rows:
        print(
            f"{r['lam']:>5} {r['episodes']:>2} {r['workers']:>8} {r['one_task_per_candidate']:>14} "
            f"{r['chosen']:>28} {r['tasks']:>6} {r['chosen_efficiency']:>10}"
        )
    return 0


def _cmd_bench_evolve(args: argparse.Namespace) -> int:
    from services.run.bench import bench_evolve

    report = bench_evolve(args.workers)
    if args.json:
        print(json.dumps(report))
    else:
        for key, value in report.items():
            print(f"{key:<32} {value}")
    return 0


def _cmd_bench_env(args: argparse.Namespace) -> int:
    from services.playback.env import bench_env

    report = bench_env(repetitions=args.repetitions, steps=args.steps)
    if args.json:
        print(json.dumps(report))
    else:
        print(
            f"World.step {report['us_world_step_median']:8.1f} µs, env step {report['us_env_step_median']:8.1f} µs "
            f"(median of {args.repetitions}): ratio {report['ratio']:.2f}"
        )
    return 0


def _cmd_bench_storage(args: argparse.Namespace) -> int:
    from services.benchmarks.databases import databases, is_empty
    from services.benchmarks.storage_cost import bench_storage
    from worker.errors import ConfigError

    with databases(args.database_url) as urls:
        for label, url in urls:
            if args.database_url and not is_empty(url):
                raise ConfigError(
                    "database-url",
                    f"the {label} database is not empty: bench storage writes a run into it; give an empty one",
                )
        report = bench_storage(urls, generations=args.generations, lam=args.lam)
    if args.json:
        print(json.dumps(report))
        return 0
    print(
        f"a generation of μ {report['mu']} × {report['genes']} genes (state {report['state_bytes']} bytes), "
        f"λ {report['lam']}; medians of {report['generations']} generations and {report['reads']} reads, ms"
    )
    names = list(report["databases"][0]["ms"])
    print(f"{'':<20}" + "".join(f"{d['backend']:>16}" for d in report["databases"]))
    for name in names:
        print(f"{name:<20}" + "".join(f"{d['ms'][name]:>10.2f} ×{d['ratio'][name]:<4.2f}" for d in report["databases"]))
    return 0


def _cmd_bench_api(args: argparse.Namespace) -> int:
    from services.benchmarks.api_load import ROUTES, bench_api
    from services.benchmarks.databases import databases

    if args.seconds <= 0:
        raise ValueError(f"--seconds must be above 0, got {args.seconds}")
    with databases(args.database_url) as urls:
        report = bench_api(urls, tuple(args.route) or ROUTES, args.connections, args.seconds, args.rounds)
    if args.json:
        print(json.dumps(report))
        return 0
    print(
        f"{report['connections']} keep-alive connections, {report['seconds']:g} s a route a round, median of "
        f"{report['rounds']} rounds, {report['cpus']} CPUs shared by server and clients"
    )
    for d in report["databases"]:
        print(d["backend"])
        for r in d["routes"]:
            print(
                f"  {r['route']:<22} {r['per_second']:>8.0f}/s  p50 {r['p50_ms']:>6.2f} ms  p99 {r['p99_ms']:>7.2f} ms"
                f"  errors {r['errors']}  ×{r['ratio']:.2f}"
            )
    return 0
