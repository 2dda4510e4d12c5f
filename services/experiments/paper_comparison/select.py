"""The protocol's selection rule, applied to finished tuning folders, and its result frozen as settings files.

    python -m services.experiments.paper_comparison.select TUNING_DIR SETTINGS_DIR [--protocol FILE]

TUNING_DIR holds one comparison folder per (arm, setting), named ``<arm>-<setting>``, each with its
``summary.json``. Per arm, the setting whose tuning trials have the highest mean of the per-trial mean
resources collected wins; a tie (equal to two decimals) goes to the higher mean packages unpacked (to two
decimals), then to the cheaper setting (world steps per trial), then to ``P`` (docs/results/small/PROTOCOL.md).
Nothing is chosen until every arm has all its settings done. Each arm's choice is written as
``SETTINGS_DIR/<arm>.json`` (settings_files.py) with the whole tuning record it was chosen from; an arm in
``SHARES`` gets the file of the arm it shares a setting with (composite-F1 runs composite-F2's).
"""

from __future__ import annotations

import argparse
import json
from dataclasses import dataclass
from pathlib import Path

from services.experiments.paper_comparison.arms import arms_for
from services.run.experiment import ExperimentSpec
from services.run.presets import ALLOCATION_PREFIX, PRESETS
from worker.errors import ConfigError

SETTINGS = {"composite-F2": ("P", "A", "LA"), "single-a-F2": ("P", "G40", "E1"), "single-b-F2": ("P", "G40", "E1")}
"""The settings each arm may try (PROTOCOL.md), by the names of their tuning folders."""
SHARES = {"composite-F1": "composite-F2"}
PRESET_SETTING = "P"
ABLATED = "composite-F2"
"""The arm whose frozen setting is taken apart by the ablation (PROTOCOL.md)."""
BUDGET_KEYS = ("mu", "lam", "generations", "episodes")


@dataclass(frozen=True)
class Tried:
    setting: str
    overrides: dict
    collected: tuple[float, ...]
    unpacked: tuple[float, ...]
    world_steps: int
    folder: str

    @property
    def mean_collected(self) -> float:
        return sum(self.collected) / len(self.collected)

    @property
    def mean_unpacked(self) -> float:
        return sum(self.unpacked) / len(self.unpacked)

    def rank(self) -> tuple:
        """Larger is better: collected, then unpacked (each rounded to two decimals: equal there is a tie),
        then cheaper, then P."""
        return (
            round(self.mean_collected, 2),
            round(self.mean_unpacked, 2),
            -self.world_steps,
            self.setting == PRESET_SETTING,
        )

    def record(self) -> dict:
        return {
            "setting": self.setting,
            "overrides": self.overrides,
            "collected": list(self.collected),
            "unpacked": list(self.unpacked),
            "mean_collected": round(self.mean_collected, 4),
            "mean_unpacked": round(self.mean_unpacked, 4),
            "world_steps_per_trial": self.world_steps,
            "folder": self.folder,
        }


def _arm(name: str):
    fitness = name.rsplit("-", 1)[1]
    return next(a for a in arms_for((fitness,)) if a.name == name)


def tried(tuning: Path, arm: str, setting: str) -> Tried | None:
    """One setting's tuning result, or None while its folder has no summary."""
    folder = tuning / f"{arm}-{setting}"
    path = folder / "summary.json"
    if not path.is_file():
        return None
    summary = json.loads(path.read_text())
    trials = summary["table"].get(arm, {}).get("trials", [])
    if summary.get("left_out") or len(trials) != summary.get("trials", len(trials)):
        return None  # a setting is done when every one of its tuning trials is
    a = _arm(arm)
    spec = ExperimentSpec.make(a.experiment, a.fitness, summary["preset"], 0, summary.get("overrides") or {})
    return Tried(
        setting,
        dict(summary.get("overrides") or {}),
        tuple(t["collected"] for t in trials),
        tuple(t["unpacked"] for t in trials),
        spec.world_steps(),
        str(folder),
    )


def choose(tuning: Path, settings: dict[str, tuple[str, ...]] = SETTINGS) -> dict[str, tuple[Tried, list[Tried]]]:
    """Each arm's chosen setting and everything it tried; refused while any setting is unfinished."""
    results = {arm: [tried(tuning, arm, s) for s in names] for arm, names in settings.items()}
    missing = [f"{arm}-{s}" for arm, names in settings.items() for s, r in zip(names, results[arm]) if r is None]
    if missing:
        raise ConfigError("tuning", f"not every setting is done, so none is chosen yet; unfinished: {missing}")
    return {arm: (max(rs, key=Tried.rank), rs) for arm, rs in results.items()}


def write_settings(chosen: dict[str, tuple[Tried, list[Tried]]], out: Path, protocol: str) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    written = []
    files = {arm: arm for arm in chosen} | {arm: source for arm, source in SHARES.items() if source in chosen}
    for arm, source in files.items():
        best, everything = chosen[source]
        doc = {
            "arm": arm,
            "setting": best.setting,
            "overrides": best.overrides,
            "chosen_by": f"the selection rule of {protocol}",
            **({"shares_the_setting_of": source} if source != arm else {}),
            "tuning": [t.record() for t in everything],
        }
        path = out / f"{arm}.json"
        path.write_text(json.dumps(doc, indent=2) + "\n")
        written.append(path)
    return written


def ablation_variants(overrides: dict, preset: str) -> dict[str, dict]:
    """Each change of a frozen composite setting applied alone to the preset, by name ``key=value``. A budget
    key that the setting overrides for the arbitrator's stage too (``allocation_<key>``) changed only the
    leaves there, so alone it pins the arbitrator's stage at the preset's value."""
    allocation = PRESETS[preset].allocation
    out = {}
    for key, value in sorted(overrides.items()):
        change = {key: value}
        if key in BUDGET_KEYS and f"{ALLOCATION_PREFIX}{key}" in overrides:
            change[f"{ALLOCATION_PREFIX}{key}"] = getattr(allocation, key)
        out[f"{key}={value}"] = change
    return out


def write_ablation(chosen: dict[str, tuple[Tried, list[Tried]]], out: Path, preset: str) -> list[Path]:
    """The ablation's variant files (settings_files.py) under ``out``: none when the arm kept the preset."""
    best, _ = chosen[ABLATED]
    variants = ablation_variants(best.overrides, preset)
    if variants:
        out.mkdir(parents=True, exist_ok=True)
    written = []
    for name, overrides in variants.items():
        path = out / f"{ABLATED}+{name}.json"
        path.write_text(
            json.dumps(
                {
                    "arm": ABLATED,
                    "variant": name,
                    "overrides": overrides,
                    "ablates": {"setting": best.setting, "overrides": best.overrides},
                },
                indent=2,
            )
            + "\n"
        )
        written.append(path)
    return written


if __name__ == "__main__":
    p = argparse.ArgumentParser(prog="python -m services.experiments.paper_comparison.select")
    p.add_argument("tuning", type=Path)
    p.add_argument("settings", type=Path)
    p.add_argument("--protocol", default="docs/results/small/PROTOCOL.md")
    p.add_argument("--ablation", type=Path, help="where the ablation's variant files go (default: SETTINGS/ablation)")
    a = p.parse_args()
    try:
        chosen = choose(a.tuning)
    except ConfigError as exc:
        p.exit(2, f"error: {exc}\n")
    for path in write_settings(chosen, a.settings, a.protocol):
        doc = json.loads(path.read_text())
        print(f"{path}: {doc['setting']} {doc['overrides']}")
    preset = json.loads((a.tuning / f"{ABLATED}-{PRESET_SETTING}" / "summary.json").read_text())["preset"]
    for path in write_ablation(chosen, a.ablation or a.settings / "ablation", preset):
        print(f"{path}: {json.loads(path.read_text())['overrides']}")
