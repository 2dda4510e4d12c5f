"""The comparison's report: a README with the tables, beside the figures of ``figures.py`` and the snapshots
of the best composite controller (cf. the paper's Fig. 7)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from services.experiments.paper_comparison.figures import render_figures
from services.experiments.paper_comparison.rows import (
    base_of,
    is_composite,
    is_rule,
    is_single,
    is_variant,
    paper_value,
    seeds,
    trial_values,
    trials,
)
from worker.controllers.swarm import controller_from_artefact
from worker.episode import run_episode
from worker.render import snapshot_sheet
from worker.sim.config import WorldConfig, replace_config
from worker.sim.trajectory import Trajectory
from worker.sim.world import World


def render_report(summary, histories, best_composite, out: Path, log=print) -> None:
    render_figures(summary, histories, out)

    snapshot = None
    if best_composite is not None:
        _, artefact, arm, trial = best_composite
        world = World(
            replace_config(
                WorldConfig(),
                **{k: tuple(v) if isinstance(v, list) else v for k, v in (summary.get("world") or {}).items()},
            )
        )
        traj = Trajectory(world.config, 50)
        run_episode(
            world,
            controller_from_artefact(artefact, world.config.n_robots),
            summary["report_layouts"][0],
            summary["report_steps"],
            traj,
        )
        snapshot_sheet(traj).save(out / "snapshots.png")
        snapshot = f"{arm}, trial {trial}"

    _write_readme(summary, out, snapshot)
    log(f"report written to {out / 'README.md'}")


def _regenerate_flags(summary) -> str:
    """The flags of the report's layouts, the settings files, per-arm trials and the stage cache, where they
    differ from the command's defaults."""
    from services.experiments.paper_comparison.run import REPORT_LAYOUTS, REPORT_STEPS

    flags = ""
    if len(summary["report_layouts"]) != REPORT_LAYOUTS:
        flags += f" --report-layouts {len(summary['report_layouts'])}"
    if summary["report_steps"] != REPORT_STEPS:
        flags += f" --report-steps {summary['report_steps']}"
    settings = summary.get("arm_settings") or {}
    if settings.get("folder"):
        flags += f" --settings {settings['folder']}"
    for arm, v in (settings.get("arms") or {}).items():
        if v.get("trials") not in (None, summary["trials"]):
            flags += f" --arm-trials {arm}={v['trials']}"
    if settings.get("variants"):
        flags += f" --variants {settings['variants']}"
    if settings.get("stage_cache") is False:
        flags += " --no-stage-cache"
    return flags


def _cache_note(summary) -> str:
    """Which trials took stages from the stage cache, and from which run."""
    lines = []
    for arm, v in summary["table"].items():
        if is_rule(arm) or v.get("baseline"):
            continue
        for t, trial in trials(summary, arm):
            cached = trial.get("cached_stages") or {}
            by_source: dict[str, list[str]] = {}
            for stage, source in cached.items():
                by_source.setdefault(source, []).append(stage)
            for source, stages in by_source.items():
                lines.append(f"* {arm} trial {t}: {', '.join(stages)} from {source}")
    if not lines:
        return ""
    return (
        "\nStages taken from the stage cache (the same plan, seed, frozen champions, world and software as a "
        "stage another run here evolved, so the same bits; `services/run/stage_cache.py`):\n\n"
        + "\n".join(lines)
        + "\n"
    )


def _ablation_section(summary) -> str:
    """Each variant beside its arm, trial by trial on the same seeds, with the rule allocation over each
    trial's leaves (described, not tested: a variant's few trials cannot reach significance)."""
    t = summary["table"]
    variants = [a for a in t if is_variant(summary, a) and not is_rule(a)]
    if not variants:
        return ""
    per_arm = (summary.get("arm_settings") or {}).get("arms") or {}

    def values(arm, key):
        return {n: e[key] for n, e in trials(summary, arm)} if arm in t else {}

    lines = []
    for v in variants:
        base = base_of(summary, v)
        shared = sorted(k for k in values(v, "collected") if k in values(base, "collected"))
        change = ", ".join(
            f"`{k} = {json.dumps(x)}`" for k, x in sorted((per_arm.get(v, {}).get("overrides") or {}).items())
        )
        for key, label in (("collected", "collected"), ("unpacked", "unpacked")):
            mine, theirs = values(v, key), values(base, key)
            rule = values(v, f"rule_{key}")
            lines.append(
                f"| {v} | {change or 'the preset'} | {label} | "
                + ", ".join(f"{mine[k]:.2f}" for k in sorted(mine))
                + f" | {_fmt(t[v][key])} | "
                + ", ".join(f"{theirs[k]:.2f}" for k in shared)
                + " | "
                + ", ".join(f"{rule[k]:.2f}" for k in sorted(rule))
                + " |"
            )
    return (
        "## Ablation\n\nEach variant runs its setting against the preset on the first trials' seeds; beside it, "
        "its arm's values on the same trials, and the variant's own leaves under the rule allocation. A "
        "variant's few trials describe, they do not test.\n\n"
        "![each variant beside its arm on the same trials, every trial's point](ablation.png)\n\n"
        "| variant | setting | metric | per trial | mean ± sd | its arm, same trials | rule allocation, per trial |\n"
        "| --- | --- | --- | --- | --- | --- | --- |\n" + "\n".join(lines) + "\n\n"
    )


def _cost_section(summary) -> str:
    """The paper preset's cost from this comparison's own step times, with the cluster efficiencies."""
    cost = summary["paper_cost"]
    own = cost.get("stage_step_seconds") or {}
    bench = (
        "`swarmevo bench sim`, measured on this machine during the report"
        if cost.get("measured", True)
        else "given with `--step-us`"
    )
    timed = "\n".join(
        f"| {stage} | {v['median'] * 1e6:.0f} | {len(v['runs'])} | "
        f"{min(v['runs']) * 1e6:.0f}–{max(v['runs']) * 1e6:.0f} |"
        for stage, v in own.items()
    )
    clusters = sorted(
        int(k.rsplit("_", 1)[1])
        for k in (cost["arms"][0] if cost["arms"] else {})
        if k.startswith("hours_on_") and k != "hours_on_cores"
    )
    head = " | ".join(f"hours on {w} workers (efficiency by stage)" for w in clusters)
    rows = "\n".join(
        f"| {r['arm']} | {r['world_steps']:.3g} | {r['core_hours']:,.0f} | "
        + " | ".join(
            f"{r[f'hours_on_{w}']:,.1f} ({', '.join(f'{e:.2f}' for e in r[f'efficiency_{w}'])})" for w in clusters
        )
        + " |"
        for r in cost["arms"]
    )
    untimed = sorted({s.split(" ")[0] for r in cost["arms"] for s in r.get("timed_by", []) if "bench sim" in s})
    fallback = (
        f"\nStages not run here ({', '.join(untimed)}) take {cost['us_per_step']:.0f} µs per world step ({bench}).\n"
        if untimed
        else ""
    )
    table = (
        "Core-µs per world step of each stage in this comparison's own runs (generation seconds × workers "
        "over world steps, with the controllers being evolved; the two middle composite stages share "
        "the workers and are timed together; median over runs):\n\n"
        "| stage | core-µs per step | runs | range |\n| --- | --- | --- | --- |\n" + timed + "\n"
        if own
        else "No stage was timed here.\n"
    )
    return (
        table + fallback + "\nTen trials per arm as in the paper; wall hours on a cluster are each stage's core "
        "time over workers × the granularity model's predicted efficiency (`services/run/granularity.py`) "
        "for its λ, episodes and episode time, the stages one after another:\n\n"
        f"| arm | world steps | core-hours | {head} |\n| --- | --- | --- |{' --- |' * len(clusters)}\n" + rows + "\n"
    )


def _fmt(ms):
    return f"{ms[0]:.2f} ± {ms[1]:.2f}"


def _table_rows(summary) -> list[str]:
    """The main table's rows: each row's mean ± sd, and the paper's value where it reports one."""
    rows = []
    for arm, v in summary["table"].items():
        paper = paper_value(summary, arm)
        p = "– | –" if paper is None else f"{paper[0]:.2f} | {paper[1]:.2f}"
        if paper is not None and is_single(summary, arm):
            p = "about 10 | 0"
        n = len(v["trials"]) if "trials" in v else f"{len(summary['report_layouts'])} layouts"
        name = f"{arm} (baseline)" if v.get("baseline") else arm
        rows.append(f"| {name} | {n} | {_fmt(v['collected'])} | {_fmt(v['unpacked'])} | {p} |")
    return rows


def _write_readme(summary, out: Path, snapshot) -> None:
    rows = _table_rows(summary)
    facts = _what_the_numbers_say(summary)
    sections = (
        _trial_section(summary)
        + _ablation_section(summary)
        + _significance_section(summary)
        + _allocation_section(summary)
        + _champions_section(summary)
    )
    overrides = summary.get("overrides") or {}
    flags = "".join(f" --set {k}={json.dumps(v)}" for k, v in sorted(overrides.items()))  # as --set parses it
    base = summary.get("baseline")
    arms_flags = (
        (
            f" --arms {','.join(a for a in summary['arms'] if not is_variant(summary, a))}"
            if summary.get("arms_subset")
            else ""
        )
        + (f" --baseline {base['folder']}" if base else "")
        + "".join(
            f" --{k.replace('_', '-')} {summary[k]}"
            for k in ("first_seed", "layout_seed")
            if summary.get(k) is not None
        )
        + _regenerate_flags(summary)
    )
    documents = summary.get("documents")
    command = (
        f"swarmevo experiment compare {' '.join(documents)}" if documents else "swarmevo experiment paper-comparison"
    )
    fitness_flag = "" if documents else f" --fitness {summary.get('fitness', 'both')}"
    settings = (
        (
            f"Preset `{summary['preset']}` with overrides: "
            + ", ".join(f"`{k} = {json.dumps(v)}`" for k, v in sorted(overrides.items()))
            + ".\n\n"
        )
        if overrides
        else ""
    )
    per_arm = (summary.get("arm_settings") or {}).get("arms") or {}
    if (summary.get("arm_settings") or {}).get("folder"):
        settings = (
            "Each arm's setting (its settings file):\n\n"
            + "\n".join(
                f"* {arm}: {v.get('setting') or 'unnamed'}, "
                + (", ".join(f"`{k} = {json.dumps(x)}`" for k, x in sorted(v["overrides"].items())) or "the preset")
                + f"; {v['trials']} trials"
                for arm, v in per_arm.items()
            )
            + "\n\n"
        )
    base_note = (
        f"\nRows marked *(baseline)* are {', '.join(base['arms'])} as reported in `{base['folder']}` on the "
        "same report layouts and steps, run there with that folder's own settings, not this one's.\n"
        if base and base["arms"]
        else ""
    )
    left_out = (
        f"\nLeft out, cancelled before they finished: {', '.join(summary['left_out'])}.\n"
        if summary.get("left_out")
        else ""
    )
    rule_note = (
        "\nA row *rule allocation over …'s leaves* runs that arm's three evolved leaves under a hand-written "
        "arbitrator (a resource at hand → transportation, else a package in view → decomposition, else "
        "exploration; `worker/protocols.py::RuleAllocation`). It is not the paper's method but a "
        "yardstick: it tells how good the leaves are apart from how well the evolved arbitrator "
        "allocates them.\n"
        if any(is_rule(a) for a in summary["table"])
        else ""
    )
    regenerate = f"{command} --preset {summary['preset']} --trials {summary['trials']}{fitness_flag}{arms_flags}{flags}"
    no_subtasks = "No composite arm was run: no subtask stages."
    text = f"""# The paper's comparison at preset `{summary["preset"]}`

Regenerate: `{regenerate} --out DIR`
(then copy DIR's README and PNGs here).

{settings}
Each arm's champion (the arbitrator for composite arms, the network for single arms) was evaluated on
{len(summary["report_layouts"])} report layouts that no run saw in training or selection, for
{summary["report_steps"]} steps (the paper's episode length is 6000); mean ± sd over an arm's trials
of the per-trial mean over those layouts. The scripted reference policy ran on the same layouts (sd over layouts).

| arm | trials | resources collected | packages unpacked | paper: collected | paper: unpacked |
| --- | --- | --- | --- | --- | --- |
{chr(10).join(rows)}
{left_out}{base_note}{rule_note}{_cache_note(summary)}
{_per_trial_section(summary)}
![resources collected and packages unpacked per arm, every trial's point, cf. Fig. 5 middle and right](results.png)

## Fitness trajectories

![fitness of the top-level stage per arm, cf. Fig. 5 left](fitness.png)

{"![fitness of the subtasks in the composite arms, cf. Fig. 6](subtasks.png)" if snapshot else no_subtasks}

## Snapshots of the best composite controller

{f"![{snapshot} on the first report layout, cf. Fig. 7](snapshots.png)" if snapshot else "No composite arm was run."}

{sections}## Compute

* world steps: {summary["world_steps"]:,} (training and held-out selection; the report's evaluation adds
  {summary["report_world_steps"]:,})
* wall time: {summary["wall_seconds"]:.0f} s on a machine of {summary["cores"]} core(s): the time the runs spent
  evolving, per run the union of the intervals of the generations it evolved itself, summed over the runs
  (not counted: a stop between invocations, a stage taken from the stage cache, and the held-out selection
  between stages, whose world steps the line above counts)

## What the paper preset would cost

{_cost_section(summary)}
## What the numbers say

{facts}
"""
    (out / "README.md").write_text(text)


def _seed_list(summary, name: str) -> str:
    """A row's trials and their seeds, a run of three or more as a range."""
    numbers = [n for n, _ in trials(summary, name)]
    run_seeds = seeds(summary, name)
    if run_seeds is None:
        return f"{len(numbers)} (trials {', '.join(str(n) for n in numbers)})"
    contiguous = run_seeds == list(range(run_seeds[0], run_seeds[-1] + 1))
    shown = f"{run_seeds[0]}–{run_seeds[-1]}" if contiguous and len(run_seeds) > 2 else ", ".join(map(str, run_seeds))
    return f"{len(numbers)} ({shown})"


def _per_trial_section(summary) -> str:
    """Every row's value of every trial, with their median and mean ± sd: the unit of the tests."""
    lines = []
    for name, row in summary["table"].items():
        if not trials(summary, name):
            continue
        label = f"{name} (baseline)" if row.get("baseline") else name
        for key in ("collected", "unpacked"):
            values = trial_values(summary, name, key)
            lines.append(
                f"| {label} | {key} | {_seed_list(summary, name)} | "
                + ", ".join(f"{v:.2f}" for v in values)
                + f" | {float(np.median(values)):.2f} | {_fmt(row[key])} |"
            )
    if not lines:
        return ""
    return (
        "Per trial (the unit of every test below): each trial's champion's mean over the report layouts, in "
        "seed order.\n\n"
        "| row | metric | trials (seeds) | every trial | median | mean ± sd |\n| --- | --- | --- | --- | --- | --- |\n"
        + "\n".join(lines)
        + "\n"
    )


def _what_the_numbers_say(summary) -> str:
    """A claim only where the protocol's rule allows one (the trial-level test's Holm-adjusted p below 0.05
    and A₁₂ above 0.5); the means alone, said to be untested, where no such test was run."""
    tests = summary.get("trial_tests") or []
    if tests:
        lines = [
            f"* {r['arm']} against {r['against']}, {r['metric']}: difference of the means "
            f"{r['bootstrap']['difference']:+.2f} over {r['trials'][0]} against {r['trials'][1]} trials, adjusted "
            f"p = {r['p_holm']:.3g}, A₁₂ = {r['a12']:.2f}: "
            + ("**shown**." if r["holds"] else "not shown (the rule asks for p < 0.05 and A₁₂ > 0.5).")
            for r in tests
        ]
        shown = sum(r["holds"] for r in tests)
        return (
            "\n".join(lines)
            + f"\n\n{shown} of the {len(tests)} comparisons are shown by the trial-level test; a comparison that "
            "is not shown is not claimed, whatever its means say."
        )
    table = summary["table"]
    composite = [a for a in table if is_composite(summary, a) and not is_variant(summary, a)]
    single = [a for a in table if is_single(summary, a) and not is_variant(summary, a)]
    if not (composite and single):
        return "Only one kind of arm was run."
    return (
        "\n".join(
            f"* {a}: collected {table[a]['collected'][0]:.2f}, unpacked {table[a]['unpacked'][0]:.2f}; the single "
            "arms: "
            + ", ".join(f"{b} {table[b]['collected'][0]:.2f} / {table[b]['unpacked'][0]:.2f}" for b in single)
            + "."
            for a in composite
        )
        + "\n\nMeans only: too few trials for the trial-level test (at least 2 a side, at most 20 in all), so "
        "nothing here is a claim."
    )


def _trial_section(summary) -> str:
    rows = summary.get("trial_tests") or []
    if not rows:
        return ""
    lines = [
        f"| {r['arm']} − {r['against']} | {r['metric']} | {r['trials'][0]} / {r['trials'][1]} | "
        f"{r['bootstrap']['difference']:+.2f} [{r['bootstrap']['low']:+.2f}, {r['bootstrap']['high']:+.2f}] | "
        f"{r['mann_whitney']['u']:.1f} | {r['mann_whitney']['p']:.3g} | {r['p_holm']:.3g} | {r['a12']:.2f} | "
        f"{'yes' if r['holds'] else 'no'} |"
        for r in rows
    ]
    return f"""## Composite against the single arms, over trials

The unit is the trial: each trial's value is its champion's mean over the report layouts. Exact two-sided
Mann–Whitney U on the trial values (every split of the pooled trials enumerated, mid-ranks for ties), Holm's
correction over the {len(rows)} tests, Vargha–Delaney A₁₂ (the chance that a composite trial beats a single
one), and the difference of the arm means with a 95 % bootstrap interval that resamples whole trials. A claim
holds where the adjusted p is below 0.05 and A₁₂ > 0.5 (`docs/results/small/PROTOCOL.md`).

| comparison | metric | trials | difference [95 % CI] | U | p | p (Holm) | A₁₂ | holds |
| --- | --- | --- | --- | --- | --- | --- | --- | --- |
{chr(10).join(lines)}

"""


def _significance_section(summary) -> str:
    rows = summary.get("significance") or []
    if not rows:
        return ""
    n = len(summary["report_layouts"])
    lines = [
        f"| {r['arm']} − {r['against']} | {r['metric']} | {r['bootstrap']['difference']:+.2f} "
        f"[{r['bootstrap']['low']:+.2f}, {r['bootstrap']['high']:+.2f}] | {r['mann_whitney']['u']:.0f} | "
        f"{r['mann_whitney']['p']:.3g} |"
        for r in rows
    ]
    return f"""## Per layout (secondary, conditional on these champions)

Every trial's per-layout results pooled ({n} layouts × the arm's trials per group): the difference of the means
with its 95 % percentile bootstrap interval (10,000 resamples), and the Mann–Whitney U test (two-sided, normal
approximation with tie and continuity corrections; `services/experiments/paper_comparison/stats.py`).
It treats every layout of every trial as independent, so it says how these champions compare on unseen
layouts, not how reliably each arm's evolution produces such champions: that is the test over trials.

| comparison | metric | difference [95 % CI] | U | p |
| --- | --- | --- | --- | --- |
{chr(10).join(lines)}

"""


def _percent(shares) -> str:
    return " / ".join(f"{100 * v:.0f} %" for v in shares)


def _allocation_section(summary) -> str:
    table = summary["table"]
    rows = []
    for arm, v in table.items():
        if not is_composite(summary, arm) or "trials" not in v:
            continue
        for t, trial in trials(summary, arm):
            if "shares_by_window" not in trial:
                continue
            windows = trial["shares_by_window"]
            size = summary["report_steps"] // max(len(windows), 1)
            early, late = windows[0], windows[-1]
            rows.append(
                f"| {arm} trial {t} | {_percent(trial['subtask_shares'])} | {_percent(early)} | {_percent(late)} |"
            )
    if not rows:
        return ""
    return f"""## The evolved arbitrators' use of their leaves

Shares of robot-steps in exploration / decomposition / transportation on the report layouts: over the
whole episode, in its first {size} steps and in its last {size} (every window is in `summary.json`,
`shares_by_window`).

| run | whole episode | first {size} steps | last {size} steps |
| --- | --- | --- | --- |
{chr(10).join(rows)}

"""


def _champions_section(summary) -> str:
    shipped = summary.get("champions") or {}
    if not shipped:
        return ""
    rows = [
        f"| {arm} | {c['trial']} | {c['heldout_fitness']:.1f} | [{c['file']}]({c['file']}) |"
        for arm, c in shipped.items()
    ]
    first = summary["report_layouts"][0]
    return f"""## Champions

Every trial's champion is in `champions/<arm>/trial-<k>.json`, listed with its run, seed, setting and
held-out fitness in `champions/<arm>/index.json`. The best trial's champion of every arm, chosen on its
held-out fitness (never on the report layouts), is `champions/<arm>.json`. Check
a row on a report layout: `swarmevo simulate --controller champions/ARM.json --seed {first} --steps
{summary["report_steps"]}` (the layouts are listed in `summary.json`).

| arm | trial | held-out fitness | artefact |
| --- | --- | --- | --- |
{chr(10).join(rows)}

"""
