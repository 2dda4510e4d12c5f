"""Comparisons: experiment paper-comparison (the paper's arms) and experiment compare (any documents)."""

from __future__ import annotations

import os
from pathlib import Path

from services.cli.arguments import non_negative, parse_overrides, positive, positive_float
from worker.errors import ConfigError, shown
from worker.names import FINAL_FITNESS, PRESET_NAMES


def register(sub) -> None:
    p = sub.add_parser("experiment", help="the paper's experiments")
    ex = p.add_subparsers(dest="experiment_name", required=True)
    c = ex.add_parser("paper-comparison", help="the six arms of Fig. 5 (or the F2 ones), resumable, with a report")
    _comparison_arguments(c)
    c.add_argument("--fitness", choices=(*FINAL_FITNESS, "both"), default="both", help="which arms (default: all six)")
    c.add_argument(
        "--arms",
        type=lambda v: tuple(x for x in v.split(",") if x),
        metavar="ARM[,ARM]",
        help="only these arms, e.g. composite-F2 (default: every arm of --fitness)",
    )
    c.add_argument(
        "--baseline",
        type=Path,
        metavar="DIR",
        help="another comparison folder whose report supplies the arms this one does not run "
        "(same report layouts and steps), e.g. a new setting of composite-F2 against its singles",
    )
    c.add_argument(
        "--settings",
        type=Path,
        metavar="DIR",
        help="a folder of frozen settings files, DIR/<arm>.json for every arm run, each "
        '{"arm": ARM, "setting": NAME, "overrides": {...}}: the arm runs with those overrides '
        "(on top of --set), e.g. docs/results/small/v3/settings",
    )
    c.add_argument(
        "--variants",
        type=Path,
        metavar="DIR",
        help="an ablation's variants, DIR/<arm>+<variant>.json each "
        '{"arm": ARM, "variant": NAME, "overrides": {...}}, run beside the arms in the same '
        "folder (so their unchanged stages come from the stage cache) and described, not tested",
    )
    c.set_defaults(func=_cmd_comparison)
    d = ex.add_parser(
        "compare",
        help="experiment documents side by side, as paper-comparison compares the "
        "paper's arms: resumable, the same report",
    )
    d.add_argument(
        "documents",
        nargs="+",
        type=Path,
        metavar="FILE",
        help="experiment documents (YAML or JSON) of one world, each an arm under its own name",
    )
    _comparison_arguments(d)
    d.set_defaults(func=_cmd_compare)


def _comparison_arguments(c) -> None:
    c.add_argument("--preset", required=True, choices=PRESET_NAMES)
    c.add_argument("--trials", type=positive, default=1)
    c.add_argument("--out", type=Path, required=True)
    c.add_argument("--workers", type=positive, default=os.cpu_count() or 1)
    c.add_argument("--report-layouts", type=positive, default=20, help="layouts of the report's evaluation")
    c.add_argument("--report-steps", type=positive, default=6000, help="episode length of the report's evaluation")
    c.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="override a preset value for every arm, as for evolve (e.g. collision_weight=0.0333); "
        "a folder keeps the settings it was started with",
    )
    c.add_argument(
        "--first-seed",
        type=non_negative,
        default=1000,
        metavar="SEED",
        help="trial t runs with seed SEED + t (default 1000, the v1 and v2 comparisons' seeds)",
    )
    c.add_argument(
        "--layout-seed",
        type=non_negative,
        default=2_718_281,
        metavar="SEED",
        help="the seed the report's layouts are drawn from (default: the v1 and v2 report layouts); "
        "a protocol keeps tuning layouts and report layouts apart with two seeds",
    )
    c.add_argument(
        "--arm-trials",
        action="append",
        default=[],
        metavar="ARM=N",
        help="run N trials of ARM instead of --trials (e.g. composite-F1=5); repeat for more arms",
    )
    c.add_argument(
        "--no-stage-cache",
        action="store_true",
        help="evolve every stage, even one that another run in the folder has evolved with the same "
        "plan, seed and frozen champions (by default it is copied from that run)",
    )
    c.add_argument(
        "--step-us",
        type=positive_float,
        metavar="µS",
        help="µs per world step for the paper preset's cost (default: measured during the report; "
        "give `swarmevo bench sim`'s figure from a quiet machine)",
    )


def _cmd_comparison(args) -> int:
    import logging

    from services.experiments.paper_comparison.run import run_comparison

    logging.basicConfig(level=logging.WARNING)
    fitness = FINAL_FITNESS if args.fitness == "both" else (args.fitness,)
    run_comparison(
        args.preset,
        args.trials,
        args.out,
        args.workers,
        fitness,
        log=lambda m: print(m, flush=True),
        report_layouts=args.report_layouts,
        report_steps=args.report_steps,
        arms=args.arms,
        overrides=parse_overrides(args.set),
        step_us=args.step_us,
        baseline=args.baseline,
        first_seed=args.first_seed,
        layout_seed=args.layout_seed,
        settings=args.settings,
        arm_trials=parse_arm_trials(args.arm_trials),
        stage_cache=not args.no_stage_cache,
        variants=args.variants,
    )
    return 0


def _cmd_compare(args) -> int:
    import logging

    from services.experiments.paper_comparison.run import run_comparison
    from services.run.documents.parse import load_source

    logging.basicConfig(level=logging.WARNING)
    documents = {}
    for path in args.documents:
        source = load_source(path)
        name = source.get("name") if isinstance(source, dict) else None
        name = name if isinstance(name, str) and name else path.stem
        if name in documents:
            raise ConfigError("documents", f"two documents are named {name!r}; an arm is known by its name")
        documents[name] = source
    run_comparison(
        args.preset,
        args.trials,
        args.out,
        args.workers,
        log=lambda m: print(m, flush=True),
        report_layouts=args.report_layouts,
        report_steps=args.report_steps,
        overrides=parse_overrides(args.set),
        step_us=args.step_us,
        first_seed=args.first_seed,
        layout_seed=args.layout_seed,
        arm_trials=parse_arm_trials(args.arm_trials),
        stage_cache=not args.no_stage_cache,
        documents=documents,
        document_files=[str(p) for p in args.documents],
    )
    return 0


def parse_arm_trials(items: list[str]) -> dict[str, int]:
    """``ARM=N`` pairs of ``--arm-trials``; the arm names are checked against the arms run."""

    out = {}
    for item in items:
        arm, sep, n = item.rpartition("=")  # a variant's name may hold "=" itself
        if not sep or not arm or not n.isdigit() or int(n) < 1:
            raise ConfigError("--arm-trials", f"expects ARM=N with N a positive integer, got {shown(item)}")
        out[arm] = int(n)
    return out
