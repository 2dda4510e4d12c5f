"""PNG plots of fitness trajectories, like the paper's Fig. 5 (left) and Fig. 6. Headless (Agg)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from worker.names import Stage

SUBTASKS = (Stage.EXPLORATION, Stage.DECOMPOSITION, Stage.TRANSPORTATION)


def _plot(ax, rows, label):
    gens = [r["generation"] for r in rows]
    ax.plot(gens, [r["best"] for r in rows], label=f"{label} best")
    ax.plot(gens, [r["mean"] for r in rows], "--", label=f"{label} mean")


def fitness_plots(history: list[dict], out_dir: Path) -> list[Path]:
    """fitness.png: the top-level stage (allocation or single network); subtasks.png: the three subtasks."""
    by_stage: dict[str, list[dict]] = {}
    for row in history:
        by_stage.setdefault(row["stage"], []).append(row)
    written = []
    top = [s for s in by_stage if s not in SUBTASKS]
    if top:
        fig, ax = plt.subplots(figsize=(6, 4))
        for s in top:
            _plot(ax, by_stage[s], s)
        ax.set_xlabel("generation")
        ax.set_ylabel("fitness")
        ax.set_title("Fitness trajectory (cf. paper Fig. 5, left)")
        ax.legend()
        fig.tight_layout()
        path = out_dir / "fitness.png"
        fig.savefig(path, dpi=100)
        plt.close(fig)
        written.append(path)
    subs = [s for s in SUBTASKS if s in by_stage]
    if subs:
        fig, axes = plt.subplots(1, len(subs), figsize=(4 * len(subs), 3.5), squeeze=False)
        for ax, s in zip(axes[0], subs):
            _plot(ax, by_stage[s], s)
            ax.set_title(s)
            ax.set_xlabel("generation")
        axes[0][0].set_ylabel("fitness")
        fig.suptitle("Subtask fitness (cf. paper Fig. 6)")
        fig.tight_layout()
        path = out_dir / "subtasks.png"
        fig.savefig(path, dpi=100)
        plt.close(fig)
        written.append(path)
    return written
