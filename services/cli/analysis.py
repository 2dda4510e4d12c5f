"""``swarmevo analyze``: champions × a grid of conditions × layouts, in a folder that resumes."""

from __future__ import annotations

import argparse
import os
import shlex
import sys
from pathlib import Path

from services.cli.arguments import episode_steps, non_negative, positive
from worker.errors import ConfigError


def _sigma(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a σ (a number ≥ 0), got {text!r}") from None
    if not value >= 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"expected a σ (a number ≥ 0), got {text!r}")
    return value


def _objects(text: str) -> tuple[int, int]:
    resources, sep, packages = text.partition("+")
    if not sep or not resources.isdigit() or not packages.isdigit():
        raise argparse.ArgumentTypeError(f"expected RESOURCES+PACKAGES, e.g. 10+5, got {text!r}")
    return int(resources), int(packages)


def register(sub) -> None:
    p = sub.add_parser(
        "analyze",
        help="champions under other swarm sizes, failures and noise, over many layouts "
        "(Ray tasks through the evolution's evaluator; resumable)",
    )
    p.add_argument(
        "champions",
        nargs="+",
        type=Path,
        metavar="CHAMPION",
        help="controller artefacts (SPEC §8), each named in the table by its file name",
    )
    p.add_argument(
        "--robots", type=positive, nargs="+", default=[], metavar="N", help="swarm sizes (default: each champion's own)"
    )
    p.add_argument(
        "--arena",
        choices=("same", "scaled"),
        default="same",
        help="another swarm size in the champion's arena (same), or in one scaled to keep its density "
        "of robots and objects (scaled: both sides × √(N/n), objects × N/n)",
    )
    p.add_argument(
        "--failures",
        type=non_negative,
        nargs="+",
        default=[0],
        metavar="K",
        help="robots that fail for good (wheels 0, gripper off), default 0",
    )
    p.add_argument(
        "--failure-step",
        type=non_negative,
        default=0,
        metavar="T",
        help="the step from which the K robots have failed (default 0: from the start)",
    )
    p.add_argument(
        "--failures-first",
        action="store_true",
        help="the first K robots fail (default: K drawn by each layout's failure stream)",
    )
    p.add_argument(
        "--noise",
        type=_sigma,
        nargs="+",
        default=[0.0],
        metavar="σ",
        help="σ of the Gaussian noise on the IR and camera inputs (default 0)",
    )
    p.add_argument(
        "--actuator-noise",
        type=_sigma,
        nargs="+",
        default=[0.0],
        metavar="σ",
        help="σ of the relative noise on each wheel speed (default 0)",
    )
    p.add_argument(
        "--objects",
        type=_objects,
        nargs="+",
        default=[],
        metavar="R+P",
        help="resources and packages, e.g. 10+5 20+10 (default: each champion's own)",
    )
    p.add_argument("--layouts", type=positive, default=20, help="layouts per champion and condition (default 20)")
    p.add_argument(
        "--layout-seed",
        type=non_negative,
        metavar="SEED",
        help="the seed the layouts are drawn from (default: the analysis's own, apart from the "
        "comparison's tuning and report layouts)",
    )
    p.add_argument("--steps", type=episode_steps, default=6000, help="episode length (default 6000)")
    p.add_argument("--out", type=Path, required=True, help="the folder: its database, table and plots")
    p.add_argument("--workers", type=positive, default=os.cpu_count() or 1)
    p.add_argument("--address", help="a Ray cluster to join (default: RAY_ADDRESS, else a local Ray)")
    p.set_defaults(func=_cmd_analyze)


def _cmd_analyze(args) -> int:
    import logging

    from services.analysis.folder import analyze_in_folder
    from services.analysis.grid import Grid
    from services.analysis.spec import ANALYSIS_SEED, AnalysisSpec, Champion
    from services.run.evaluators import evaluator_for
    from worker.controllers.artefact import ArtefactError, load

    logging.basicConfig(level=logging.WARNING)
    champions = []
    for path in args.champions:
        try:
            document = load(path).to_json()
        except ArtefactError as exc:
            raise ConfigError(str(path), str(exc)) from None
        champions.append(Champion(path.stem, document))
    grid = Grid(
        robots=tuple(args.robots),
        arena=args.arena,
        failures=tuple(args.failures),
        failure_step=args.failure_step,
        failures_first=args.failures_first,
        sensor_noise=tuple(args.noise),
        actuator_noise=tuple(args.actuator_noise),
        objects=tuple(args.objects),
    )
    spec = AnalysisSpec(
        tuple(champions),
        grid,
        args.layouts,
        ANALYSIS_SEED if args.layout_seed is None else args.layout_seed,
        args.steps,
    )
    spec.check_placement()  # every condition checked before anything runs
    print(
        f"{len(spec.champions)} champions × {len(spec.cells)} cells × {spec.layouts} layouts: "
        f"{spec.world_steps():.3g} world steps",
        flush=True,
    )
    command = (
        "swarmevo " + " ".join(shlex.quote(a) for a in sys.argv[1:])
        if sys.argv[1:2] == ["analyze"]
        else "swarmevo analyze …"
    )
    summary = analyze_in_folder(
        spec, args.out, lambda: evaluator_for(args.workers, args.address), command, log=lambda m: print(m, flush=True)
    )
    print(f"{len(summary['rows'])} rows: {args.out / 'README.md'}, {args.out / 'analysis.json'}")
    return 0
