"""``swarmevo experiment paper-comparison``: the paper's six-arm comparison (Fig. 5), resumable.

Every arm × trial is a run in a SQLite file inside the output folder, executed by the same coordinator
as the service; interrupting the command and starting it again resumes each run from its last committed
generation. When every run is done, each arm's champion (the arbitrator, or the single network) is
evaluated on 20 report layouts (seeds never used in training or selection) at the paper's episode length,
beside the scripted reference policy, and the report is written.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
from collections.abc import Callable
from dataclasses import asdict, dataclass
from datetime import datetime
from pathlib import Path
from typing import Any

import numpy as np

from services.experiments.paper_comparison.arms import Arm, arms_for
from services.experiments.paper_comparison.baseline import baseline_arms, load_baseline
from services.experiments.paper_comparison.cost import paper_cost, step_seconds
from services.experiments.paper_comparison.rows import SCRIPTED, mean_sd, rule_row
from services.experiments.paper_comparison.settings_files import load_arm_settings, load_variants
from services.experiments.paper_comparison.stats import bootstrap_difference, mann_whitney_u, trial_tests
from services.run.checkpoint import artefact_from
from services.run.coordinator import Coordinator
from services.run.documents.compile import DocumentSpec, paper_document
from services.run.documents.parse import load_source
from services.run.evaluators import evaluator_for
from services.run.folder_run import described, same_run
from services.run.stage_cache import behaviour
from services.run.submit import submit
from storage.door import open_repository
from storage.records import CANCELLED, SUCCEEDED
from worker.controllers.swarm import controller_from_artefact
from worker.episode import run_episode, run_scripted
from worker.errors import ConfigError
from worker.names import Experiment, FinalFitness, PresetName, Stage
from worker.protocols import STAGES, RuleAllocation
from worker.seeding import generator
from worker.sim.config import WorldConfig
from worker.sim.world import World

SUBTASKS = (Stage.EXPLORATION, Stage.DECOMPOSITION, Stage.TRANSPORTATION)
REPORT_LAYOUTS = 20
EPOCH = datetime(1970, 1, 1)  # the stores' naive UTC times, in seconds
REPORT_STEPS = 6000  # the paper's M for the full task
REPORT_SEED = 2_718_281
"""The layouts of the v1 and v2 reports (and of the probes that tuned v2's composite setting)."""
FIRST_TRIAL_SEED = 1000
ARM_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._+=-]{0,63}")
PAPER_DOCUMENTS = (
    Path(__file__).resolve().parents[3] / "experiments" / PresetName.PAPER
)  # experiments/paper/ (the paper's arms; the same word as its preset)


def report_seeds(n: int = REPORT_LAYOUTS, layout_seed: int = REPORT_SEED) -> list[int]:
    """The ``n`` layouts a comparison reports on, drawn from ``layout_seed`` (a protocol names one set for
    tuning and another for the report, docs/results/small/PROTOCOL.md)."""
    rng = generator(layout_seed)
    return [int(s) for s in rng.integers(0, 2**31, n)]


def paper_source(arm) -> dict:
    """A paper arm's shipped document (experiments/paper/<arm>.yaml), or the same built here when this
    swarmevo runs without its checkout."""
    path = PAPER_DOCUMENTS / f"{arm.base}.yaml"
    return load_source(path) if path.is_file() else paper_document(arm.experiment, arm.fitness)


def document_arm(name: str, source: dict) -> Arm:
    if not ARM_NAME.fullmatch(name) or name.lower() == "index" or name.lower().endswith(".json"):
        raise ConfigError(
            "documents",
            f"{name!r} cannot name an arm: it names its files in the folder "
            "(letters, digits, '.', '_', '+', '=', '-'; not 'index', not ending in '.json')",
        )
    spec = DocumentSpec.make(source)
    return Arm(spec.experiment, spec.fitness, named=name, root=spec.document.tree.name)


def _queue(repo, specs: dict[tuple[str, int], DocumentSpec], log) -> dict[tuple[str, int], str]:
    """Run ids by (arm, trial), submitting those not in the file yet; a run there with another spec is an error."""
    existing = {r.name: r for r in repo.list_runs(limit=10_000)[0]}
    names = {key: f"{key[0]}-trial{key[1]}" for key in specs}
    for key, name in names.items():  # all checked before anything is submitted
        if name in existing and not same_run(existing[name], specs[key]):
            raise ConfigError(
                "out",
                f"{name} in this folder was run as {described(existing[name].spec)}, not "
                f"as {described(specs[key].as_dict())}; give another --out for other settings",
            )
    for key, name in names.items():
        if name not in existing:
            existing[name] = submit(repo, specs[key], name)
            log(f"queued {name}: {specs[key].world_steps():,} world steps")
    return {key: existing[name].id for key, name in names.items()}


def run_comparison(
    preset: str,
    trials: int,
    out: Path,
    workers: int,
    fitness: tuple[str, ...] = (FinalFitness.F1, FinalFitness.F2),
    log=print,
    report_layouts: int = REPORT_LAYOUTS,
    report_steps: int = REPORT_STEPS,
    arms: tuple[str, ...] | None = None,
    overrides: dict | None = None,
    step_us: float | None = None,
    baseline: Path | None = None,
    first_seed: int = FIRST_TRIAL_SEED,
    layout_seed: int = REPORT_SEED,
    settings: Path | None = None,
    arm_trials: dict[str, int] | None = None,
    stage_cache: bool = True,
    variants: Path | None = None,
    documents: dict[str, dict] | None = None,
    document_files: list[str] | None = None,
) -> dict:
    """``first_seed``: trial t's run seed is first_seed + t; ``layout_seed``: which layouts the report uses;
    ``settings``: a folder of each arm's frozen setting (settings_files.py), on top of ``overrides``;
    ``arm_trials``: arms that run another number of trials than ``trials``; ``stage_cache``: take a stage
    another run in the folder has evolved with the same key from it (services/run/stage_cache.py);
    ``variants``: a folder of an ablation's variants of the arms (settings_files.py), run beside them;
    ``documents``: experiment documents by name, compared instead of the paper's arms (each arm of the paper
    is its shipped document, experiments/paper/)."""
    overrides = dict(overrides or {})
    if documents:
        sources = dict(documents)
        chosen = [document_arm(name, source) for name, source in sources.items()]
    else:
        chosen = arms_for(fitness, arms)
        sources = {a.name: paper_source(a) for a in chosen}
    ablation = load_variants(variants, preset, fitness) if variants is not None else {}
    chosen += list(ablation)
    sources.update({a.name: sources.get(a.base) or paper_source(a) for a in ablation})
    arm_trials = dict(arm_trials or {})
    unknown = sorted(set(arm_trials) - {a.name for a in chosen})
    if unknown:
        raise ConfigError("arm-trials", f"{unknown} are not among the arms run: {[a.name for a in chosen]}")
    count = {a.name: arm_trials.get(a.name, trials) for a in chosen}
    frozen = (
        load_arm_settings(settings, [a.name for a in chosen if not a.variant], preset) if settings is not None else {}
    )
    frozen.update({a.name: v for a, v in ablation.items()})
    setting_of = {a.name: {**overrides, **(frozen[a.name].overrides if a.name in frozen else {})} for a in chosen}
    seeds = report_seeds(report_layouts, layout_seed)
    base = load_baseline(baseline, seeds, report_steps) if baseline is not None else None
    # Built (and so validated) before anything is written: bad settings leave no folder behind. Trial by
    # trial, so that an interrupted comparison has whole trials of every arm, not every trial of some arms.
    specs = {
        (arm.name, t): DocumentSpec.make(sources[arm.name], preset, first_seed + t, setting_of[arm.name])
        for t in range(max(count.values()))
        for arm in chosen
        if t < count[arm.name]
    }
    trials = max(count.values())
    worlds = {spec.world for spec in specs.values()}
    if len(worlds) > 1:
        raise ConfigError(
            "documents",
            "the arms are set in different worlds, so their report layouts would "
            "not be the same; compare documents of one world",
        )
    world = worlds.pop()
    out.mkdir(parents=True, exist_ok=True)
    # The folder's own database; one made by an earlier swarmevo is brought up to date, as resuming it needs.
    # Its busy timeout stays below half the coordinator's 10 s lease, as the service's.
    repo = open_repository(
        f"sqlite:///{out.resolve() / 'comparison.db'}", busy_timeout_ms=3000, upgrade_old=True, log=log
    )
    runs = _queue(repo, specs, log)
    evaluator = evaluator_for(workers)
    # A short lease: after an interrupted invocation, the next one takes the runs over quickly.
    coordinator = Coordinator(repo, evaluator, lease_seconds=10, poll_seconds=0.5, max_runs=1, stage_cache=stage_cache)
    coordinator.serve(exit_when_idle=True)
    coordinator.join()
    status = {key: repo.get_run(rid).status for key, rid in runs.items()}
    failed = [f"{a}-trial{t}" for (a, t), st in status.items() if st not in (SUCCEEDED, CANCELLED)]
    if failed:
        raise RuntimeError(f"runs did not succeed: {failed}")
    finished = {key for key, st in status.items() if st == SUCCEEDED}
    return write_report(
        ReportInputs(
            repo,
            chosen,
            trials,
            runs,
            finished,
            preset,
            out,
            workers,
            log,
            seeds,
            report_steps,
            overrides,
            arms_subset=arms is not None,
            step_us=step_us,
            baseline=(baseline, base) if base is not None else None,
            seeds_of_trials={"first_seed": first_seed, "layout_seed": layout_seed},
            world=world,
            documents=list(document_files or sorted(documents)) if documents else None,
            arm_settings={
                "folder": str(settings) if settings is not None else None,
                "arms": {
                    a: {
                        "setting": frozen[a].setting if a in frozen else "",
                        "overrides": setting_of[a],
                        "trials": count[a],
                    }
                    for a in count
                },
                "stage_cache": stage_cache,
                "variants": str(variants) if variants is not None else None,
            },
        )
    )


def evaluate_on_layouts(
    artefact, seeds, steps, rule_allocation: bool = False, config: WorldConfig | None = None
) -> list[dict]:
    """Episode metrics of a champion on ``seeds`` in the world ``config`` (default: the paper's); a composite
    under the rule allocation if asked."""
    world = World(config or WorldConfig())
    n = world.config.n_robots
    ctl = RuleAllocation(artefact, n) if rule_allocation else controller_from_artefact(artefact, n)
    return [run_episode(world, ctl, s, steps).as_dict() for s in seeds]


class _SubtaskWindows:
    """A swarm controller that counts its robot-steps per subtask in windows of ``window`` steps."""

    def __init__(self, inner, counts: np.ndarray, window: int) -> None:
        self.inner, self.counts, self.window = inner, counts, window

    def reset(self) -> None:
        self.inner.reset()
        self.t = 0

    def act(self, obs):
        wheels, gripper, subtask = self.inner.act(obs)
        self.counts[self.t // self.window] += np.bincount(subtask, minlength=len(SUBTASKS) + 1)[: len(SUBTASKS)]
        self.t += 1
        return wheels, gripper, subtask


def allocation_over_time(
    artefact, seeds, steps, window: int = 1000, config: WorldConfig | None = None
) -> tuple[list[dict], list[list[float]]]:
    """Episode metrics of a composite champion on ``seeds``, and its robot-steps' shares of exploration,
    decomposition and transportation in each ``window`` of steps, over all the episodes (the same
    episodes as ``evaluate_on_layouts``, a step at a time to see the subtasks)."""
    world = World(config or WorldConfig())
    counts = np.zeros((-(-steps // window), len(SUBTASKS)))
    ctl = _SubtaskWindows(controller_from_artefact(artefact, world.config.n_robots), counts, window)
    episodes = [run_episode(world, ctl, s, steps).as_dict() for s in seeds]
    totals = counts.sum(axis=1, keepdims=True)
    return episodes, (counts / np.where(totals > 0, totals, 1)).round(4).tolist()


def subtask_shares(episodes: list[dict]) -> list[float]:
    """Robot-steps in exploration, decomposition and transportation, as shares of all three."""
    steps = np.array([[e[f"steps_{name}"] for name in SUBTASKS] for e in episodes], dtype=float).sum(axis=0)
    return (steps / max(steps.sum(), 1.0)).round(4).tolist()


def significance(table: dict, arms) -> list[dict]:
    """Each composite arm against each single arm of the same fitness, over every trial's per-layout
    results: Mann–Whitney U and a bootstrap interval of the difference of the means."""
    rows = []
    arms = [a for a in arms if not a.variant]  # an ablation's variants are described, not tested
    for comp in (a for a in arms if a.experiment == Experiment.COMPOSITE and a.name in table):
        for single in (
            a for a in arms if a.experiment != Experiment.COMPOSITE and a.fitness == comp.fitness and a.name in table
        ):
            for key in ("collected", "unpacked"):
                x = [v for t in table[comp.name]["trials"] for v in t["layouts"][key]]
                y = [v for t in table[single.name]["trials"] for v in t["layouts"][key]]
                rows.append(
                    {
                        "arm": comp.name,
                        "against": single.name,
                        "metric": key,
                        "mann_whitney": mann_whitney_u(x, y),
                        "bootstrap": bootstrap_difference(x, y),
                    }
                )
    return rows


def trial_significance(table: dict, arms) -> list[dict]:
    """Each composite arm against each single arm of the same fitness over the per-trial values (the
    protocol's primary tests), where both arms have at least two trials."""
    groups = {}
    arms = [a for a in arms if not a.variant]  # an ablation's variants are described, not tested
    for comp in (a for a in arms if a.experiment == Experiment.COMPOSITE and a.name in table):
        for single in (
            a for a in arms if a.experiment != Experiment.COMPOSITE and a.fitness == comp.fitness and a.name in table
        ):
            for key in ("collected", "unpacked"):
                x = [t[key] for t in table[comp.name]["trials"]]
                y = [t[key] for t in table[single.name]["trials"]]
                if len(x) >= 2 and len(y) >= 2 and len(x) + len(y) <= 20:
                    groups[(comp.name, single.name, key)] = (x, y)
    return trial_tests(groups)


def ship_champions(
    repo, arms, trials, runs, finished, out: Path, arm_overrides: dict[str, dict] | None = None, settings=None
) -> dict:
    """Every trial's champion as ``out/champions/<arm>/trial-<k>.json`` (with ``index.json``: run id, seed,
    setting, held-out fitness, the stages taken from the stage cache), and the best trial's (chosen on
    held-out fitness, never on report layouts) as ``out/champions/<arm>.json``, with the preset overrides
    the arm ran under (``arm_overrides``) in the index."""
    shipped = {}
    for arm in arms:
        top = arm.top
        best = None
        per_trial = {}
        for t in (t for t in range(trials) if (arm.name, t) in finished):
            run = repo.get_run(runs[(arm.name, t)])
            champ = repo.champion_of(run.id, top)
            folder = out / "champions" / arm.name
            folder.mkdir(parents=True, exist_ok=True)
            document = repo.artefact(champ.artefact_sha256)
            (folder / f"trial-{t}.json").write_text(document)
            per_trial[f"trial-{t}"] = {
                "trial": t,
                "run_id": run.id,
                "seed": run.spec["seed"],
                "setting": (settings or {}).get(arm.name),
                "overrides": run.spec.get("overrides") or {},
                "heldout_fitness": champ.heldout_fitness,
                "artefact_sha256": champ.artefact_sha256,
                "file": f"trial-{t}.json",
                "cached_stages": repo.stage_sources(run.id),
                # the leaves it ran on by content (a cached stage's run id above says only where they came from)
                "leaves_sha256": leaves_sha256(artefact_from(document)),
            }
            if best is None or champ.heldout_fitness > best[1].heldout_fitness:
                best = (t, champ)
        if per_trial:
            (out / "champions" / arm.name / "index.json").write_text(json.dumps(per_trial, indent=2))
        if best is None:
            continue
        t, champ = best
        path = out / "champions" / f"{arm.name}.json"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(repo.artefact(champ.artefact_sha256))
        shipped[arm.name] = {
            "arm": arm.name,
            "trial": t,
            "trials": len(per_trial),  # chosen among the arm's own trials (--arm-trials gives some arms fewer)
            "heldout_fitness": champ.heldout_fitness,
            "overrides": dict((arm_overrides or {}).get(arm.name) or {}),
            "file": f"champions/{arm.name}.json",
            "report": "README.md",
        }
    if shipped:  # what `swarmevo champions import` records of each file's origin (services/run/references.py)
        (out / "champions" / "index.json").write_text(
            json.dumps({a: {**v, "file": f"{a}.json", "report": "../README.md"} for a, v in shipped.items()}, indent=2)
        )
    return shipped


def leaves_sha256(artefact) -> dict[str, str]:
    """Each leaf of a composite by content: the SHA-256 of its document without provenance (the stage cache's
    comparison, services/run/stage_cache.py); empty for a single network."""
    return {
        c.task: hashlib.sha256(json.dumps(behaviour(c), sort_keys=True, separators=(",", ":")).encode()).hexdigest()
        for c in artefact.children
    }


def has_paper_leaves(artefact) -> bool:
    return [c.task for c in artefact.children] == list(SUBTASKS)


def collected_and_unpacked(episodes: list[dict]) -> tuple[float, float]:
    return (
        float(np.mean([e["resources_collected"] for e in episodes])),
        float(np.mean([e["packages_unpacked"] for e in episodes])),
    )


def _run_seconds(repo, run_ids) -> float:
    """Time the runs spent evolving: per run, the union of the intervals of the generations it evolved itself
    (each ends at its commit and lasts its ``seconds``; the two middle composite stages overlap and count
    once). A stage from the stage cache is left out: its generations are copies, committed when adopted, and
    their time is counted in the run that evolved them. Not a run's span from first claim to last commit,
    which counts every stop between sessions."""
    total = 0.0
    for rid in run_ids:
        cached = repo.stage_sources(rid)
        spans = []
        for g in repo.generation_metrics(rid, limit=1_000_000):
            if g.stage in cached:
                continue
            end = (g.committed_at - EPOCH).total_seconds()  # naive UTC, as stored: no local clock changes
            spans.append((end - float(g.metrics.get("seconds") or 0.0), end))
        reached = -math.inf
        for a, b in sorted(spans):
            total += max(0.0, b - max(a, reached))
            reached = max(reached, b)
    return total


@dataclass(frozen=True)
class ReportInputs:
    """What a report is made of: the folder's runs, the ``finished`` (arm, trial) ones among them (the
    others were cancelled by their user), the report layouts ``seeds`` of ``steps`` steps, and how the
    comparison was run. ``baseline``: (folder, its summary), whose rows stand in for the arms not run here;
    ``arm_settings``: each arm's setting, overrides and trials (run_comparison)."""

    repo: Any
    arms: list[Arm]
    trials: int
    runs: dict[tuple[str, int], str]
    finished: set[tuple[str, int]]
    preset: str
    out: Path
    workers: int | None
    log: Callable[[str], None]
    seeds: list[int]
    steps: int
    overrides: dict | None = None
    arms_subset: bool = False
    step_us: float | None = None
    baseline: tuple[Path, dict] | None = None
    seeds_of_trials: dict | None = None
    arm_settings: dict | None = None
    world: WorldConfig | None = None
    documents: list[str] | None = None


def write_report(inputs: ReportInputs) -> dict:
    """Evaluate every finished trial's champion, add the reference rows, compute the statistics and the
    cost, then write ``summary.json``, the README and the figures."""
    from services.experiments.paper_comparison.report import render_report

    i = inputs
    table, histories, best_composite = evaluate_arms(i)
    fitness = sorted({a.fitness for a in i.arms})
    pulled = add_reference_rows(i, table, tuple(fitness))
    summary = {
        "preset": i.preset,
        "trials": i.trials,
        "fitness": fitness[0] if len(fitness) == 1 else "both",
        "arms": [a.name for a in i.arms],
        "arms_subset": i.arms_subset,
        "overrides": dict(i.overrides or {}),
        "left_out": [f"{a}-trial{t}" for (a, t) in i.runs if (a, t) not in i.finished],
        **(i.seeds_of_trials or {}),
        "report_layouts": i.seeds,
        "report_steps": i.steps,
        "table": table,
        **measure_cost(i, table),
        "baseline": {"folder": str(i.baseline[0]), "arms": [a.name for a in pulled]} if i.baseline else None,
        **comparison_tests(table, [*i.arms, *pulled]),
        "arm_settings": i.arm_settings,
        "documents": i.documents,
        "arm_kinds": {
            a.name: {
                "experiment": a.experiment,
                "fitness": a.fitness,
                "top": a.top,
                "variant_of": a.base if a.variant else None,  # an ablation's variant: the arm it varies
            }
            for a in i.arms
        },
        "world": {k: v for k, v in asdict(i.world).items() if getattr(WorldConfig(), k) != v} if i.world else {},
        "champions": ship_champions(
            i.repo, i.arms, i.trials, i.runs, i.finished, i.out, _arm_overrides(i), _setting_names(i)
        ),
    }
    (i.out / "summary.json").write_text(json.dumps(summary, indent=2))
    render_report(summary, histories, best_composite, i.out, i.log)
    return summary


def _arm_overrides(i: ReportInputs) -> dict[str, dict]:
    arms = (i.arm_settings or {}).get("arms", {})
    return {a.name: (arms.get(a.name) or {}).get("overrides", i.overrides or {}) for a in i.arms}


def _setting_names(i: ReportInputs) -> dict[str, str]:
    return {a: v["setting"] for a, v in ((i.arm_settings or {}).get("arms") or {}).items() if v.get("setting")}


def evaluate_arms(i: ReportInputs) -> tuple[dict, dict, tuple | None]:
    """Each arm's row (and its rule-allocation row) from its finished trials' champions on the report
    layouts; the trials' fitness histories; and the best composite champion (collected, artefact, arm,
    trial) for the snapshots."""
    table: dict = {}
    histories = {}
    best_composite = None
    names = {rid: f"{a}-trial{t}" for (a, t), rid in i.runs.items()}
    for arm in i.arms:
        per_trial = []
        for t in (t for t in range(i.trials) if (arm.name, t) in i.finished):
            rid = i.runs[(arm.name, t)]
            row, artefact = _evaluate_trial(i, arm, t, rid, names)
            per_trial.append(row)
            if arm.experiment == Experiment.COMPOSITE and not arm.variant:
                if best_composite is None or row["collected"] > best_composite[0]:
                    best_composite = (row["collected"], artefact, arm.name, t)
            histories[(arm.name, t)] = [g.metrics for g in i.repo.generations(rid, limit=100_000)]
            i.log(
                f"{arm.name} trial {t}: collected {row['collected']:.2f}, unpacked {row['unpacked']:.2f} "
                f"on {len(i.seeds)} layouts"
            )
        if not per_trial:
            continue
        table[arm.name] = _row(per_trial, "collected", "unpacked")
        if arm.experiment == Experiment.COMPOSITE and all("rule_collected" in x for x in per_trial):
            table[rule_row(arm.name)] = _row(per_trial, "rule_collected", "rule_unpacked")
    return table, histories, best_composite


def _row(per_trial: list[dict], collected: str, unpacked: str) -> dict:
    return {
        "trials": per_trial,
        "collected": mean_sd([x[collected] for x in per_trial]),
        "unpacked": mean_sd([x[unpacked] for x in per_trial]),
    }


def _evaluate_trial(i: ReportInputs, arm: Arm, t: int, rid: str, names: dict[str, str]) -> tuple[dict, dict]:
    """One trial's champion of the arm's top stage on the report layouts: its per-trial row, and the
    champion's artefact."""
    champ = i.repo.champion_of(rid, arm.top)
    artefact = artefact_from(i.repo.artefact(champ.artefact_sha256))
    composite = arm.experiment == Experiment.COMPOSITE
    if composite:
        episodes, windows = allocation_over_time(artefact, i.seeds, i.steps, config=i.world)
    else:
        episodes, windows = evaluate_on_layouts(artefact, i.seeds, i.steps, config=i.world), None
    collected, unpacked = collected_and_unpacked(episodes)
    sources = i.repo.stage_sources(rid)
    row = {
        "trial": t,
        "run_id": rid,
        "seed": i.repo.get_run(rid).spec["seed"],
        "collected": collected,
        "unpacked": unpacked,
        "cached_stages": {stage: names.get(sources[stage], sources[stage]) for stage in STAGES if stage in sources},
        "layouts": {
            "collected": [e["resources_collected"] for e in episodes],
            "unpacked": [e["packages_unpacked"] for e in episodes],
        },
    }
    if composite:
        row.update(subtask_shares=subtask_shares(episodes), shares_by_window=windows)
        if has_paper_leaves(artefact):  # the rule allocation picks among the paper's three leaves
            c, u = collected_and_unpacked(
                evaluate_on_layouts(artefact, i.seeds, i.steps, rule_allocation=True, config=i.world)
            )
            row.update(rule_collected=c, rule_unpacked=u)
    return row, artefact


def add_reference_rows(i: ReportInputs, table: dict, fitness: tuple[str, ...]) -> list[Arm]:
    """A baseline folder's rows for the arms not run here (returned), and the scripted policy's row."""
    pulled = []
    if i.baseline is not None:
        folder, base = i.baseline
        pulled = baseline_arms(base, fitness, i.arms)
        for arm in pulled:
            table[arm.name] = {**base["table"][arm.name], "baseline": str(folder)}
    scripted = [run_scripted(World(i.world or WorldConfig()), s, i.steps).as_dict() for s in i.seeds]
    table[SCRIPTED] = {
        "collected": mean_sd([e["resources_collected"] for e in scripted]),
        "unpacked": mean_sd([e["packages_unpacked"] for e in scripted]),
    }
    return pulled


def measure_cost(i: ReportInputs, table: dict) -> dict:
    """The world steps spent and evaluated, the wall time, and the paper preset's cost from the runs' own
    step times (the step time of ``bench sim`` unless ``step_us`` gives it)."""
    world_steps = sum(i.repo.get_run(rid).world_steps_done for rid in i.runs.values())
    # the evaluations run here: a baseline's rows were evaluated in their own folder
    evaluated_rows = sum(len(v.get("trials", [None])) for v in table.values() if not v.get("baseline"))
    if i.step_us is None:
        from worker.bench import bench_sim

        us, measured = bench_sim(repetitions=3, steps=1000)["us_per_step_median"], True
    else:
        us, measured = i.step_us, False
    own = step_seconds(i.repo, [i.runs[k] for k in sorted(i.finished)], i.workers)
    return {
        "world_steps": world_steps,
        "report_world_steps": evaluated_rows * len(i.seeds) * i.steps,
        "wall_seconds": round(_run_seconds(i.repo, i.runs.values()), 1),
        "workers": i.workers,
        "cores": os.cpu_count(),
        "paper_cost": {
            "us_per_step": us,
            "measured": measured,
            "stage_step_seconds": own,
            "arms": paper_cost(own, us * 1e-6),
        },
    }


def comparison_tests(table: dict, arms) -> dict:
    """The primary tests over trials, and the per-layout tests (secondary, conditional on the champions)."""
    return {"trial_tests": trial_significance(table, arms), "significance": significance(table, arms)}
