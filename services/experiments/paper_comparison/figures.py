"""The comparison's figures, like the paper's: results per arm with every trial's point (Fig. 5 middle and
right), the fitness curves of every trial with their mean (Fig. 5 left, Fig. 6), and the ablation's variants
beside their arm."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from services.experiments.paper_comparison.arms import PAPER  # noqa: E402
from worker.names import Experiment, Stage  # noqa: E402

SUBTASKS = (Stage.EXPLORATION, Stage.DECOMPOSITION, Stage.TRANSPORTATION)
RULE = "rule allocation over "
SCRIPTED = "scripted reference"
METRICS = (("collected", 0, "resources collected"), ("unpacked", 1, "packages unpacked"))


def experiment_of(summary, arm: str) -> str:
    """An arm's experiment: recorded for every arm run (a document's name says nothing), else read from a
    paper arm's name."""
    kinds = summary.get("arm_kinds") or {}
    if arm in kinds:
        return kinds[arm]["experiment"]
    return Experiment.COMPOSITE if arm.startswith(Experiment.COMPOSITE) else arm.rsplit("-", 1)[0]


def is_composite(summary, arm: str) -> bool:
    return experiment_of(summary, arm) == Experiment.COMPOSITE


def is_single(summary, arm: str) -> bool:
    return experiment_of(summary, arm) in (Experiment.SINGLE_A, Experiment.SINGLE_B)


def is_variant(name: str) -> bool:
    """An ablation's variant (``arm+key=value``), or the rule allocation over a variant's leaves."""
    return "+" in name


def owner(name: str) -> str:
    """The arm a row belongs to: a rule row's arm, else the row itself."""
    return name[len(RULE) :].removesuffix("'s leaves") if name.startswith(RULE) else name


def trial_values(summary, name: str, key: str, trials: set[int] | None = None) -> list[float]:
    """A row's value of every trial (of ``trials`` where given), in trial order: its champion's mean over the
    report layouts (for a rule row, its arm's leaves under the rule allocation). Empty for a row not made of
    trials (the scripted policy)."""
    row = summary["table"][name]
    field = f"rule_{key}" if name.startswith(RULE) else key
    rows = sorted(row.get("trials") or [], key=lambda t: t.get("trial", 0))
    return [t[field] for t in rows if trials is None or t.get("trial", 0) in trials]


def trials_of(summary, name: str) -> set[int]:
    return {t.get("trial", 0) for t in summary["table"][name].get("trials") or []}


@dataclass(frozen=True)
class Bar:
    """One bar of a results figure: its label, colour, mean ± sd per metric and every trial's value."""

    label: str
    colour: str
    mean_sd: dict[str, tuple[float, float]]
    points: dict[str, list[float]]
    paper: tuple[float, float] | None = None


def _mean_sd(values: list[float]) -> tuple[float, float]:
    return (float(np.mean(values)), float(np.std(values, ddof=1)) if len(values) > 1 else 0.0)


def _bar(summary, name: str, trials: set[int] | None = None) -> Bar:
    """A row as a bar; with ``trials``, on those trials alone (the ablation's base arm on its variants'
    seeds), its label saying so."""
    row = summary["table"][name]
    points = {key: trial_values(summary, name, key, trials) for key, _, _ in METRICS}
    if trials is None or set(trials) >= trials_of(summary, name):
        mean_sd = {key: tuple(row[key]) for key, _, _ in METRICS}
        label = name
    else:
        mean_sd = {key: _mean_sd(points[key]) for key, _, _ in METRICS}
        shown = sorted(trials_of(summary, name) & set(trials))
        label = f"{name}, trial{'s' if len(shown) > 1 else ''} {', '.join(str(t) for t in shown)}"
    return Bar(label, _colour(summary, name), mean_sd, points, _paper_value(name) if trials is None else None)


def result_bars(summary) -> list[Bar]:
    """The results figure: the arms, their rule rows and the scripted policy."""
    table = summary["table"]
    names = [a for a in table if not is_variant(a) and a != SCRIPTED] + ([SCRIPTED] if SCRIPTED in table else [])
    return [_bar(summary, a) for a in names]


def ablation_bars(summary) -> list[Bar]:
    """The ablation's figure: each variant's arm and its rule row on the variants' trials, then the variants
    and their rule rows. Empty without an ablation."""
    table = summary["table"]
    variants = [a for a in table if is_variant(a)]
    bases = {owner(v).split("+", 1)[0] for v in variants}
    shared = set().union(*(trials_of(summary, v) for v in variants)) if variants else set()
    base_rows = [a for a in table if not is_variant(a) and owner(a) in bases]
    return [_bar(summary, a, shared) for a in base_rows] + [_bar(summary, v) for v in variants]


def _colour(summary, name: str) -> str:
    if name.startswith(RULE) or name == SCRIPTED:
        return "#1b7a33"
    if is_composite(summary, name):
        return "#b08fd0" if is_variant(name) else "#7a3fb0"
    return "#888" if is_single(summary, name) else "#1b7a33"


def _paper_value(name: str) -> tuple[float, float] | None:
    exp, _, fit = name.rpartition("-")
    paper = PAPER.get((exp, fit))
    return (10.0, 0.0) if paper is None and name.startswith("single") and not is_variant(name) else paper


def _bars_with_trials(bars: list[Bar], path: Path, title: str) -> None:
    """Bars of mean ± sd over trials (the scripted policy: over layouts), every trial's value as a point,
    and the paper's mean as a black line where it reports one."""
    fig, axes = plt.subplots(1, 2, figsize=(max(10.0, 0.9 * len(bars) + 4), 4.4))
    for ax, (key, paper_idx, label) in zip(axes, METRICS):
        ax.bar(
            range(len(bars)),
            [b.mean_sd[key][0] for b in bars],
            yerr=[b.mean_sd[key][1] for b in bars],
            color=[b.colour for b in bars],
            alpha=0.75,
            capsize=3,
        )
        for i, b in enumerate(bars):
            values = b.points[key]
            if values:  # spread the trials across the bar, in trial order, so equal values stay visible
                x = i + (np.linspace(-0.25, 0.25, len(values)) if len(values) > 1 else np.zeros(1))
                ax.scatter(x, values, s=18, facecolor="white", edgecolor="black", linewidth=0.8, zorder=3)
            if b.paper is not None:
                ax.plot(i, b.paper[paper_idx], "k_", markersize=20, markeredgewidth=2, zorder=4)
        ax.set_xticks(range(len(bars)), [b.label for b in bars], rotation=30, ha="right", fontsize=8)
        ax.set_title(label, fontsize=10)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def trial_series(histories, arm: str, stage: str) -> list[np.ndarray]:
    """Every trial's best fitness per generation in one stage (a generation without a finite best is NaN)."""
    series = []
    for (a, _), history in sorted(histories.items()):
        rows = [m for m in history if m["stage"] == stage]
        if a == arm and rows:
            series.append(np.array([m["best"] if m["best"] is not None else np.nan for m in rows], dtype=float))
    return series


def _curves(ax, histories, arm: str, stage: str, colour) -> None:
    """Each trial thin, their mean (over the generations every trial has) thick."""
    series = trial_series(histories, arm, stage)
    if not series:
        return
    for s in series:
        ax.plot(np.arange(len(s)), s, color=colour, alpha=0.3, linewidth=0.8)
    n = min(len(s) for s in series)
    ax.plot(np.arange(n), np.mean([s[:n] for s in series], axis=0), color=colour, linewidth=2, label=arm)


def top_stage(summary, arm: str) -> str:
    kinds = (summary.get("arm_kinds") or {}).get(arm) or {}
    return kinds.get("top") or (Stage.ALLOCATION if is_composite(summary, arm) else experiment_of(summary, arm))


def render_figures(summary, histories, out: Path) -> list[str]:
    """Write the PNGs; return their file names."""
    arms = [a for a in summary["table"] if not is_variant(a) and a in {n for n, _ in histories}]
    colours = dict(zip(arms, plt.rcParams["axes.prop_cycle"].by_key()["color"] * 4))
    written = []

    fig, ax = plt.subplots(figsize=(6.5, 4))
    for arm in arms:
        _curves(ax, histories, arm, top_stage(summary, arm), colours[arm])
    ax.set_xlabel("generation")
    ax.set_ylabel("best fitness (thin: each trial; thick: their mean)")
    ax.set_title("Fitness trajectories (cf. paper Fig. 5, left)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "fitness.png", dpi=100)
    plt.close(fig)
    written.append("fitness.png")

    composite_arms = [a for a in arms if is_composite(summary, a)]
    if composite_arms:
        fig, axes = plt.subplots(1, 3, figsize=(12, 3.5))
        for ax, stage in zip(axes, SUBTASKS):
            for arm in composite_arms:
                _curves(ax, histories, arm, stage, colours[arm])
            ax.set_title(stage)
            ax.set_xlabel("generation")
        axes[0].set_ylabel("best fitness")
        axes[0].legend(fontsize=8)
        fig.suptitle("Subtask fitness of every trial (cf. paper Fig. 6)")
        fig.tight_layout()
        fig.savefig(out / "subtasks.png", dpi=100)
        plt.close(fig)
        written.append("subtasks.png")

    title = "mean ± sd over trials; points: every trial; black: the paper's mean"
    _bars_with_trials(result_bars(summary), out / "results.png", title)
    written.append("results.png")
    ablation = ablation_bars(summary)
    if ablation:
        _bars_with_trials(ablation, out / "ablation.png", "the ablation, each change alone; points: every trial")
        written.append("ablation.png")
    return written
