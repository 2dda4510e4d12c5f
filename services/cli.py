"""The ``swarmevo`` command line (ARCHITECTURE.md, "Interfaces users touch").

Exit codes: 0 success, 2 bad input (a flag, a controller file), 1 anything unexpected.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from worker.errors import SwarmEvoError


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


def _add_controller_choice(p: argparse.ArgumentParser) -> None:
    which = p.add_mutually_exclusive_group(required=True)
    which.add_argument("--controller", type=Path, metavar="FILE", help="a controller artefact (SPEC §8)")
    which.add_argument("--scripted", action="store_true", help="the hand-written reference policy")
    p.add_argument("--seed", type=_non_negative, required=True, help="layout seed")
    p.add_argument("--steps", type=_positive, help="episode length (default: 3000 for a sub-controller, else 6000)")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="swarmevo", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("simulate", help="run one episode and print its metrics")
    _add_controller_choice(p)
    p.add_argument("--json", action="store_true", help="print the metrics as one JSON object")
    p.set_defaults(func=_cmd_simulate)

    p = sub.add_parser("replay", help="draw an episode top-down, like the paper's Fig. 7")
    _add_controller_choice(p)
    p.add_argument("--out", type=Path, required=True, metavar="FILE.png|FILE.gif")
    p.add_argument("--every", type=_positive, default=25, help="record a frame every N steps (default 25)")
    p.set_defaults(func=_cmd_replay)

    p = sub.add_parser("bench", help="benchmarks")
    bench = p.add_subparsers(dest="bench", required=True)
    b = bench.add_parser("sim", help="µs per world step against bare Space.step")
    b.add_argument("--json", action="store_true")
    b.add_argument("--repetitions", type=_positive, default=5)
    b.add_argument("--steps", type=_positive, default=3000)
    b.set_defaults(func=_cmd_bench_sim)
    return parser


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

    report = bench_sim(repetitions=args.repetitions, steps=args.steps)
    if args.json:
        print(json.dumps(report))
    else:
        print(f"full step  {report['us_per_step_median']:8.1f} µs (median of {args.repetitions})")
        print(f"Space.step {report['us_space_step_median']:8.1f} µs")
        print(f"ratio      {report['ratio']:8.2f}")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (SwarmEvoError, ValueError) as exc:
        print(f"swarmevo {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
