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

from services.experiments.paper_comparison.rows import (  # noqa: E402
    SCRIPTED,
    base_of,
    experiment_of,
    is_composite,
    is_rule,
    is_single,
    is_variant,
    mean_sd,
    owner,
    paper_value,
    trial_values,
    trials,
)
from worker.names import Stage  # noqa: E402

SUBTASKS = (Stage.EXPLORATION, Stage.DECOMPOSITION, Stage.TRANSPORTATION)
METRICS = (("collected", 0, "resources collected"), ("unpacked", 1, "packages unpacked"))


@dataclass(frozen=True)
class Bar:
    """One bar of a results figure: its label, colour, mean ± sd per metric and every trial's value."""

    label: str
    colour: str
    mean_sd: dict[str, tuple[float, float]]
    points: dict[str, list[float]]
    paper: tuple[float, float] | None = None


def _bar(summary, name: str, only: set[int] | None = None) -> Bar | None:
    """A row as a bar; with ``only``, on those of its trials alone (the ablation's arm on its variants'
    trials), its label saying which; None where it has none of them."""
    row = summary["table"][name]
    points = {key: trial_values(summary, name, key, only) for key, _, _ in METRICS}
    mine = {t for t, _ in trials(summary, name)}
    label = name if not is_rule(name) else f"rule over {owner(name)}'s leaves"
    if only is None or only >= mine:
        spread = {key: (row[key][0], row[key][1]) for key, _, _ in METRICS}
    else:
        shown = sorted(mine & only)
        if not shown:
            return None
        spread = {key: mean_sd(points[key]) for key, _, _ in METRICS}
        label += f", trial{'s' if len(shown) > 1 else ''} {', '.join(str(t) for t in shown)}"
    paper = paper_value(summary, name) if only is None else None
    return Bar(label, _colour(summary, name), spread, points, paper)


def result_bars(summary) -> list[Bar]:
    """The results figure: the arms, their rule rows and the scripted policy."""
    table = summary["table"]
    names = [a for a in table if not is_variant(summary, a) and a != SCRIPTED]
    bars = [_bar(summary, a) for a in names + ([SCRIPTED] if SCRIPTED in table else [])]
    return [b for b in bars if b is not None]


def ablation_bars(summary) -> list[Bar]:
    """The ablation's figure, arm by arm: the arm and its rule row on its variants' trials, then each
    variant and the rule over its leaves. Empty without an ablation."""
    table = summary["table"]
    bars: list[Bar | None] = []
    for base in dict.fromkeys(b for a in table if (b := base_of(summary, a)) is not None):
        variants = [a for a in table if base_of(summary, a) == base]
        only = {t for v in variants for t, _ in trials(summary, v)}
        bars += [_bar(summary, a, only) for a in table if owner(a) == base]
        bars += [_bar(summary, v) for v in variants]
    return [b for b in bars if b is not None]


def _colour(summary, name: str) -> str:
    if is_rule(name) or name == SCRIPTED:
        return "#1b7a33"
    if is_composite(summary, name):
        return "#b08fd0" if is_variant(summary, name) else "#7a3fb0"
    return "#888" if is_single(summary, name) else "#1b7a33"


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
    arms = [a for a in summary["table"] if not is_variant(summary, a) and a in {n for n, _ in histories}]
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

    title = "mean ± sd over trials (the scripted policy: over layouts); points: every trial; black: the paper's mean"
    _bars_with_trials(result_bars(summary), out / "results.png", title)
    written.append("results.png")
    ablation = ablation_bars(summary)
    if ablation:
        _bars_with_trials(ablation, out / "ablation.png", "the ablation, each change alone; points: every trial")
        written.append("ablation.png")
    return written
