"""An analysis's table: per champion and condition, resources collected and packages unpacked (mean and
95 % interval over the layouts), and the difference from the champion's own condition on the same layout
seeds (a paired interval)."""

from __future__ import annotations

from services.analysis.spec import AnalysisSpec
from services.analysis.stats import interval, paired
from worker.controllers.artefact import world_fields

MEASURES = ("resources_collected", "packages_unpacked")
DIMENSIONS = {
    "robots": "robots in the swarm",
    "failures": "robots failed",
    "sensor_noise": "sensor noise σ",
    "actuator_noise": "actuator noise σ",
    "objects": "resources + packages",
}
"""What a grid varies, as a condition's fields, with the axis label of its plot."""


def dimension_value(row: dict, dim: str):
    v = row["condition"][dim]
    return tuple(v) if isinstance(v, list) else v


def varied(summary: dict) -> list[str]:
    """The dimensions along which the summary's conditions differ: one plot each."""
    return [d for d in DIMENSIONS if len({dimension_value(r, d) for r in summary["rows"]}) > 1]


def summarize(spec: AnalysisSpec, cells) -> dict:
    """The summary of a finished analysis from its recorded cells (storage.records.AnalysisCell)."""
    stored = {(c.champion, c.condition): c for c in cells}
    missing = [c for c in spec.cells if (c.champion, c.condition.key) not in stored]
    if missing:
        raise ValueError(f"{len(missing)} cells are not recorded yet, e.g. {missing[0].condition.key}")
    own_of = {}
    for cell in spec.cells:  # each champion's own condition comes first among its cells
        own_of.setdefault(cell.champion, cell)
    rows = []
    for cell in spec.cells:
        champion = spec.champions[cell.champion]
        own = own_of[cell.champion]
        episodes = stored[(cell.champion, cell.condition.key)].episodes
        reference = stored[(own.champion, own.condition.key)].episodes
        row = {
            "champion": champion.label,
            "condition": cell.condition.as_dict(),
            "key": cell.condition.key,
            "own": cell.condition == own.condition,
            "world": world_fields(cell.world),
            "seconds": stored[(cell.champion, cell.condition.key)].seconds,
        }
        for measure in MEASURES:
            values = [float(e[measure]) for e in episodes]
            row[measure] = {**interval(values), "per_layout": values}
            row[measure]["versus_own"] = paired(values, [float(e[measure]) for e in reference])
        rows.append(row)
    return {
        "champions": [
            {
                "label": c.label,
                "sha256": c.sha256,
                "champion_id": c.champion_id,
                "own": spec.grid.conditions(c.base)[0].as_dict(),
                "fitness": c.fitness,
            }
            for c in spec.champions
        ],
        "grid": spec.grid.as_dict(),
        "layouts": spec.layout_seeds(),
        "layout_seed": spec.layout_seed,
        "steps": spec.steps,
        "world_steps": spec.world_steps(),
        "rows": rows,
        "versus": versus(spec, rows),
    }


def versus(spec: AnalysisSpec, rows: list[dict]) -> list[dict]:
    """The first champion against each other one under every condition both were evaluated in with the
    same world (the same layouts, robot for robot): the paired difference over layouts."""
    if len(spec.champions) < 2:
        return []
    first = spec.champions[0].label
    by = {(r["champion"], r["key"]): r for r in rows}
    out = []
    for cell in spec.cells:
        other = spec.champions[cell.champion].label
        mine = by.get((first, cell.condition.key))
        if cell.champion == 0 or mine is None or mine["world"] != world_fields(cell.world):
            continue
        theirs = by[(other, cell.condition.key)]
        out.append(
            {
                "champion": first,
                "against": other,
                "condition": cell.condition.as_dict(),
                "key": cell.condition.key,
                **{m: paired(mine[m]["per_layout"], theirs[m]["per_layout"]) for m in MEASURES},
            }
        )
    return out
