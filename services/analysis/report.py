"""An analysis's files: ``analysis.json`` (the summary), ``README.md`` (the table) and one plot per varied
dimension (performance against swarm size, failures, noise or objects, one line per champion, the other
dimensions at the champion's own values where the grid has them, else at the grid's first)."""

from __future__ import annotations

import io
import json
from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from services.analysis.summary import DIMENSIONS, MEASURES, varied
from services.analysis.summary import dimension_value as _value

TITLES = {"resources_collected": "resources collected", "packages_unpacked": "packages unpacked"}


def series(summary: dict, dim: str) -> dict[str, list[dict]]:
    """Per champion, its rows along ``dim`` (sorted by it) with every other dimension held fixed."""
    out = {}
    for champion in summary["champions"]:
        rows = [r for r in summary["rows"] if r["champion"] == champion["label"]]
        own = next(r for r in rows if r["own"])
        held = {}
        for other in DIMENSIONS:
            if other == dim:
                continue
            values = [_value(r, other) for r in rows]
            held[other] = (
                _value(own, other)
                if _value(own, other) in values[1:] or len(set(values)) == 1
                else next(v for v in values[1:])
            )
        line = [r for r in rows if all(_value(r, o) == v for o, v in held.items())]
        unique = {}
        for r in line:
            unique.setdefault(_value(r, dim), r)
        out[champion["label"]] = [unique[k] for k in sorted(unique, key=lambda v: (v is None, v))]
    return out


def plot_png(summary: dict, dim: str) -> bytes:
    """The plot along ``dim`` as PNG bytes. A Figure of its own, without pyplot's global state, so that the
    api's threads may draw at once."""
    fig = Figure(figsize=(5.5 * len(MEASURES), 3.8))
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, len(MEASURES), squeeze=False)
    for ax, measure in zip(axes[0], MEASURES):
        for label, rows in series(summary, dim).items():
            xs = [_tick(_value(r, dim)) for r in rows]
            means = [r[measure]["mean"] for r in rows]
            low = [
                r[measure]["mean"] - (r[measure]["low"] if r[measure]["low"] is not None else r[measure]["mean"])
                for r in rows
            ]
            high = [
                (r[measure]["high"] if r[measure]["high"] is not None else r[measure]["mean"]) - r[measure]["mean"]
                for r in rows
            ]
            ax.errorbar(xs, means, yerr=[low, high], marker="o", capsize=3, label=label)
        ax.set_xlabel(DIMENSIONS[dim])
        ax.set_ylabel(f"{TITLES[measure]} (mean, 95 % interval)")
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=8)
    fig.suptitle(f"{len(summary['layouts'])} layouts × {summary['steps']} steps per point")
    fig.tight_layout()
    out = io.BytesIO()
    fig.savefig(out, format="png", dpi=100)
    return out.getvalue()


def plot(summary: dict, dim: str, path: Path) -> Path:
    path.write_bytes(plot_png(summary, dim))
    return path


def _tick(v):
    if v is None:
        return "own"
    return f"{v[0]}+{v[1]}" if isinstance(v, tuple) else v


def _cell(stats: dict) -> str:
    if stats["low"] is None:
        return f"{stats['mean']:.2f}"
    return f"{stats['mean']:.2f} [{stats['low']:.2f}, {stats['high']:.2f}]"


def _difference(stats: dict) -> str:
    if stats["low"] is None:
        return f"{stats['mean']:+.2f}"
    return f"{stats['mean']:+.2f} [{stats['low']:+.2f}, {stats['high']:+.2f}]"


def table(summary: dict) -> str:
    lines = [
        "| champion | robots | failed | sensor σ | actuator σ | objects | collected | Δ own | unpacked | Δ own |",
        "| --- | ---: | ---: | ---: | ---: | --- | --- | --- | --- | --- |",
    ]
    for r in summary["rows"]:
        c = r["condition"]
        objects = "own" if c["objects"] is None else f"{c['objects'][0]}+{c['objects'][1]}"
        own = " (own)" if r["own"] else ""
        col, unp = r["resources_collected"], r["packages_unpacked"]
        lines.append(
            f"| {r['champion']}{own} | {c['robots']} | {c['failures']} | {c['sensor_noise']:g} | "
            f"{c['actuator_noise']:g} | {objects} | {_cell(col)} | {_difference(col['versus_own'])} | "
            f"{_cell(unp)} | {_difference(unp['versus_own'])} |"
        )
    return "\n".join(lines)


def versus_table(summary: dict) -> str:
    lines = ["| condition | against | collected: difference | unpacked: difference |", "| --- | --- | --- | --- |"]
    for v in summary.get("versus", []):
        c = v["condition"]
        objects = "" if c["objects"] is None else f", {c['objects'][0]}+{c['objects'][1]} objects"
        lines.append(
            f"| {c['robots']} robots, {c['failures']} failed, sensor σ {c['sensor_noise']:g}, actuator σ "
            f"{c['actuator_noise']:g}{objects} | {v['against']} | {_difference(v['resources_collected'])} | "
            f"{_difference(v['packages_unpacked'])} |"
        )
    return "\n".join(lines)


def write_report(summary: dict, out: Path, meta: dict) -> list[Path]:
    """analysis.json, README.md and the plots in ``out``; ``meta``: how it was run (command, time, speed)."""
    out.mkdir(parents=True, exist_ok=True)
    written = [out / "analysis.json"]
    (out / "analysis.json").write_text(json.dumps({**summary, "run": meta}, indent=1) + "\n")
    figures = [plot(summary, d, out / f"{d}.png") for d in varied(summary)]
    written += figures
    g = summary["grid"]
    failures = (
        f"k robots fail at step {g['failure_step']} "
        f"({'the first k' if g['failures_first'] else 'drawn by the failure stream of each layout'})"
    )
    text = [
        "# Analysis: champions under other conditions",
        "",
        f"`{meta.get('command', 'swarmevo analyze')}`",
        "",
        f"{len(summary['champions'])} champions × {len({r['key'] for r in summary['rows']})} conditions × "
        f"{len(summary['layouts'])} layouts (seed {summary['layout_seed']}) × {summary['steps']} steps; "
        f"arena for other swarm sizes: {g['arena']}; {failures}.",
        "Each value is the mean over the layouts with its 95 % t interval; Δ own is the difference from the "
        "champion's own condition (the world it was evolved in, every condition off) on the same layout "
        "seeds, with its paired 95 % interval.",
        "",
        table(summary),
        "",
    ]
    if summary.get("versus"):
        first = summary["champions"][0]["label"]
        text += [
            f"## {first} against the others, condition by condition",
            "",
            f"{first}'s value minus the other's on the same layouts (the same seeds and worlds), with the "
            "paired 95 % interval: an interval above 0 is a lead that these layouts support.",
            "",
            versus_table(summary),
            "",
        ]
    if "wall_seconds" in meta:
        steps = meta.get("world_steps_this_invocation", summary["world_steps"])
        resumed = "" if steps == summary["world_steps"] else f" (the last invocation, of {summary['world_steps']:.3g})"
        text += [
            f"Wall time {meta['wall_seconds']:.0f} s on {meta.get('workers')} workers for "
            f"{steps:.3g} world steps (of 30 robots){resumed}: "
            f"{steps / max(meta['wall_seconds'], 1e-9):.0f} world steps per second.",
            "",
        ]
    text += [f"![{f.stem}]({f.name})" for f in figures]
    (out / "README.md").write_text("\n".join(text) + "\n")
    return written + [out / "README.md"]
