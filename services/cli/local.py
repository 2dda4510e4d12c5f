"""Commands that run on this machine alone: simulate, replay, evolve."""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
from pathlib import Path

from services.cli.arguments import add_controller_choice, non_negative, parse_overrides, positive, writable_file
from services.run.presets import OVERRIDES
from worker.errors import ConfigError, SwarmEvoError
from worker.names import EXPERIMENTS, FINAL_FITNESS, PRESET_NAMES


def register(sub) -> None:
    p = sub.add_parser("simulate", help="run one episode and print its metrics")
    add_controller_choice(p)
    p.add_argument("--json", action="store_true", help="print the metrics as one JSON object")
    p.set_defaults(func=_cmd_simulate)

    p = sub.add_parser("replay", help="draw an episode top-down, like the paper's Fig. 7: a picture, a GIF or an MP4")
    add_controller_choice(p)
    p.add_argument(
        "--out",
        type=writable_file,
        required=True,
        metavar="FILE.png|FILE.gif|FILE.mp4",
        help="a snapshot sheet (.png), an animation (.gif) or a video at 25 frames per second (.mp4)",
    )
    p.add_argument("--every", type=positive, default=25, help="record a frame every N steps (default 25)")
    p.add_argument("--force", action="store_true", help="replace FILE if it exists (by default it is kept)")
    p.set_defaults(func=_cmd_replay)

    p = sub.add_parser("evolve", help="evolve one experiment on this machine (no server), with a progress bar")
    p.add_argument(
        "document",
        nargs="?",
        type=Path,
        metavar="FILE",
        help="an experiment document (YAML or JSON, format swarmevo.experiment/1, e.g. "
        "experiments/paper/composite-F2.yaml); --preset and --seed then default to its own",
    )
    p.add_argument("--experiment", choices=EXPERIMENTS, help="a built-in arm (without FILE)")
    p.add_argument("--fitness", choices=FINAL_FITNESS, help="the built-in arm's final fitness (without FILE)")
    p.add_argument("--preset", choices=PRESET_NAMES)
    p.add_argument("--seed", type=non_negative)
    p.add_argument("--out", type=Path, required=True, metavar="DIR")
    p.add_argument(
        "--workers",
        type=positive,
        default=os.cpu_count() or 1,
        help="1: in this process; more: a local Ray with that many workers (default: all CPUs); "
        "with RAY_ADDRESS set, the cluster there",
    )
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help=f"override a preset value ({', '.join(OVERRIDES)}; e.g. strategy=cma); repeatable",
    )
    again = p.add_mutually_exclusive_group()
    again.add_argument(
        "--resume",
        action="store_true",
        help="go on with the run DIR holds, from its last committed generation, to the same end an uninterrupted "
        "run would reach (its settings need not be given again; if they are, they must be its own)",
    )
    again.add_argument(
        "--force", action="store_true", help="replace the run a DIR already holds (by default such a DIR is refused)"
    )
    p.set_defaults(func=_cmd_evolve)


def spec_from_args(args: argparse.Namespace):
    """A document's run (FILE, with --preset, --seed and --set on top), or a built-in arm's."""
    from services.run.documents.compile import DocumentSpec
    from services.run.documents.parse import load_source
    from services.run.experiment import ExperimentSpec

    overrides = parse_overrides(args.set)
    if args.document is not None:
        given = [f"--{k}" for k in ("experiment", "fitness") if getattr(args, k) is not None]
        if given:
            raise ConfigError(
                given[0],
                "a document names its experiment and fitness itself; give FILE or --experiment and --fitness, not both",
            )
        return DocumentSpec.make(load_source(args.document), args.preset, args.seed, overrides)
    missing = [f"--{k}" for k in ("experiment", "fitness", "preset", "seed") if getattr(args, k) is None]
    if missing:
        raise ConfigError(
            missing[0], "is required without an experiment document (FILE); missing: " + ", ".join(missing)
        )
    return ExperimentSpec.make(args.experiment, args.fitness, args.preset, args.seed, overrides)


def _cmd_evolve(args: argparse.Namespace) -> int:
    from services.run.evolve import RUN_FILES, evolve  # numba, pymunk, matplotlib: only when evolving

    given = (
        args.document is not None
        or args.set
        or any(getattr(args, k) is not None for k in ("experiment", "fitness", "preset", "seed"))
    )
    spec = spec_from_args(args) if given or not args.resume else None  # --resume alone: the run's own settings
    held = [name for name in RUN_FILES if (args.out / name).exists()]
    if held and not (args.force or args.resume):
        raise ConfigError(
            "--out",
            f"{args.out} already holds a run ({', '.join(held)}); give --resume to go on with it, --force to "
            "replace it, or another folder",
        )
    if args.force:
        for name in held:
            target = args.out / name
            if target.is_dir():
                shutil.rmtree(target)
            else:
                target.unlink()
    try:
        summary = evolve(spec, args.out, args.workers, resume=args.resume)
    except KeyboardInterrupt:
        print(
            f"interrupted: `swarmevo evolve --out {args.out} --resume` goes on from the last committed generation",
            file=sys.stderr,
        )
        return 130
    for name, champion in summary["champions"].items():
        h = champion["heldout"]
        print(
            f"{name:<15} held-out fitness {h['fitness']:10.3f}  collected {h['resources_collected']:.2f}  "
            f"unpacked {h['packages_unpacked']:.2f}  -> {args.out / champion['file']}"
        )
    print(
        f"{summary['world_steps']:,} world steps in {summary['wall_seconds']:.1f} s; history, plots and "
        f"champions in {args.out}"
    )
    return 0


def _episode(args: argparse.Namespace, record_every: int):
    from services.playback.simulation import EpisodeRequest, simulate

    request = EpisodeRequest(
        seed=args.seed,
        steps=args.steps,
        controller=None if args.scripted else args.controller,
        record_every=record_every,
    )
    return simulate(request)


def _cmd_simulate(args: argparse.Namespace) -> int:
    from worker.fitness import FITNESS

    result, _ = _episode(args, 0)
    # the episode's own numbers first, then what each of the paper's fitness functions makes of them (F_ex at
    # its default weight, 1/N collisions per robot of the paper's 30)
    metrics = {
        "seed": args.seed,
        "controller": "scripted" if args.scripted else str(args.controller),
        **result.as_dict(),
    }
    fitness = {name: fn(result) for name, fn in FITNESS.items()}
    if args.json:
        print(json.dumps({**metrics, "fitness": fitness}))
    else:
        rows = {**metrics, **{f"fitness {name}": value for name, value in fitness.items()}}
        width = max(map(len, rows))
        for key, value in rows.items():
            print(f"{key:<{width}}  {value:.4f}" if isinstance(value, float) else f"{key:<{width}}  {value}")
    return 0


def _cmd_replay(args: argparse.Namespace) -> int:
    from services.playback.jobs import MAX_REPLAY_STEPS, frames_error
    from services.playback.video import save_mp4
    from worker.render import save

    suffix = args.out.suffix.lower()
    if suffix not in (".png", ".gif", ".mp4"):
        raise SwarmEvoError(f"--out must end in .png, .gif or .mp4, got {args.out.name!r}")
    if args.out.exists() and not args.force:
        raise ConfigError("--out", f"{args.out} exists; give --force to replace it, or another file name")
    too_many = frames_error(args.steps or MAX_REPLAY_STEPS, args.every)  # the api's bound
    if too_many:
        raise ConfigError("--every", too_many)
    result, trajectory = _episode(args, args.every)
    if suffix == ".mp4":
        save_mp4(trajectory, args.out)
    else:
        save(trajectory, args.out)
    print(
        f"wrote {args.out} ({len(trajectory.frames)} frames; collected {result.resources_collected}, "
        f"unpacked {result.packages_unpacked})"
    )
    return 0
