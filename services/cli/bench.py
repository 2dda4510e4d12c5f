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
    b.add_argument("--arena", choices=("same", "scaled"), default="same",
                   help="same: the paper's arena for every swarm size; scaled: the arena and its objects grow "
                        "with the swarm, at the paper's density (default same)")
    b.set_defaults(func=_cmd_bench_sim)
    b = bench.add_parser("scaling", help="growth of the step with the swarm, sizes interleaved round by round")
    b.add_argument("--json", action="store_true")
    b.add_argument("--robots", type=positive, nargs="+", default=[30, 300],
                   help="swarm sizes, the first the reference (default 30 300)")
    b.add_argument("--arena", choices=("same", "scaled"), default="scaled",
                   help="as for bench sim (default scaled: every robot the paper's neighbourhood)")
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


def _cmd_bench_sim(args: argparse.Namespace) -> int:
    from worker.bench import bench_sim

    report = bench_sim(repetitions=args.repetitions, steps=args.steps, robots=args.robots,
                       arena=args.arena)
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
        print(f"{row['robots']:>7} {row['us_per_step_median']:>9.1f} {row['us_per_step_min']:>9.1f} "
              f"{row['growth_median']:>9.2f} {row['space_step_growth_median']:>13.2f}")
    print(f"each part's growth (µs per step at {report['sizes'][-1]['robots']} robots):")
    last = report["sizes"][-1]
    for part, g in last["parts_growth_median"].items():
        print(f"  {part:24s} {g:6.2f}×  {last['us_parts_median'][part]:8.1f} µs")
    return 0


def _cmd_bench_granularity(args: argparse.Namespace) -> int:
    from services.run.granularity import efficiency_table, measured_durations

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
        print(f"World.step {report['us_world_step_median']:8.1f} µs, env step {report['us_env_step_median']:8.1f} µs "
              f"(median of {args.repetitions}): ratio {report['ratio']:.2f}")
    return 0
