"""Arms taken from another comparison folder: a new setting of one arm, judged against arms already run.

A comparison with ``--baseline DIR`` reads DIR's ``summary.json`` for the arms it does not run itself. Their
rows were measured on the same report layouts and episode length (checked before anything runs), so the
table and the significance tests compare like with like. Each such row says where it came from.
"""

from __future__ import annotations

import json
from pathlib import Path

from services.experiments.paper_comparison.arms import ARMS, Arm
from worker.errors import ConfigError


def load_baseline(folder: Path, seeds: list[int], steps: int) -> dict:
    """DIR's summary, refused unless it was reported on ``seeds`` for ``steps`` steps."""
    path = Path(folder) / "summary.json"
    try:
        summary = json.loads(path.read_text())
    except FileNotFoundError:
        raise ConfigError("baseline", f"{folder} has no summary.json (is it a finished comparison folder?)") from None
    except (OSError, ValueError) as exc:
        raise ConfigError("baseline", f"{path} cannot be read as JSON: {exc}") from None
    if not isinstance(summary, dict) or not isinstance(summary.get("table"), dict):
        raise ConfigError("baseline", f"{path} is not a comparison summary (no table)")
    if summary.get("report_layouts") != list(seeds) or summary.get("report_steps") != steps:
        raise ConfigError(
            "baseline",
            f"{path} was reported on other layouts or steps "
            f"({len(summary.get('report_layouts') or [])} layouts, "
            f"{summary.get('report_steps')} steps; here {len(seeds)}, {steps})",
        )
    return summary


def baseline_arms(summary: dict, fitness: tuple[str, ...], own: list[Arm]) -> list[Arm]:
    """The arms of ``fitness`` in the baseline's table that this comparison does not run itself."""
    names = {a.name for a in own}
    candidates = (Arm(e, f) for e, f in ARMS if f in fitness)
    return [a for a in candidates if a.name not in names and "trials" in summary["table"].get(a.name, {})]
