"""Committed settings files: each arm's frozen setting (a protocol's tuning result), one JSON file per arm.

``DIR/<arm>.json`` is ``{"arm": "<arm>", "setting": "<name>", "overrides": {...}}``; ``overrides`` are the
preset overrides the arm runs with (as ``--set`` gives them), ``setting`` names the tuned setting for the
report, and anything else (a note, the tuning folder) is kept but not read.

An ablation's variants are files of their own, ``VARIANTS/<arm>+<variant>.json`` =
``{"arm": "<arm>", "variant": "<variant>", "overrides": {...}}``, whose overrides are the variant's whole
setting against the preset (not a change of the arm's frozen setting).
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path

from services.experiments.paper_comparison.arms import Arm, arms_for
from services.run.presets import resolve
from worker.errors import ConfigError, shown

MAX_BYTES = 64 * 1024
VARIANT_NAME = re.compile(r"[A-Za-z0-9_.=]{1,64}")


@dataclass(frozen=True)
class ArmSetting:
    arm: str
    setting: str
    overrides: dict
    file: str


def load_arm_settings(folder: Path, arms: list[str], preset: str) -> dict[str, ArmSetting]:
    """Every arm's setting from ``folder``; a missing or bad file is one ConfigError that names it."""
    if not folder.is_dir():
        raise ConfigError("settings", f"{folder} is not a folder of settings files")
    return {arm: _load(folder / f"{arm}.json", arm, preset) for arm in arms}


def load_variants(folder: Path, preset: str, fitness: tuple[str, ...]) -> dict[Arm, ArmSetting]:
    """Every ``<arm>+<variant>.json`` of ``folder``, in name order, for arms of ``fitness``."""
    if not folder.is_dir():
        raise ConfigError("variants", f"{folder} is not a folder of variant files")
    known = {a.base: a for a in arms_for(fitness)}
    out = {}
    for path in sorted(folder.glob("*.json")):
        base, plus, variant = path.stem.partition("+")
        if not plus or base not in known or not VARIANT_NAME.fullmatch(variant):
            raise ConfigError(
                f"variants {path}",
                f"must be named <arm>+<variant>.json with an arm of "
                f"{sorted(known)} and a variant of letters, digits, '_', '=' or '.'",
            )
        setting = _load(path, base, preset)
        doc = json.loads(path.read_text())
        if doc.get("variant", variant) != variant:
            raise ConfigError(f"variants {path}: variant", f"is {shown(doc['variant'])}, but the file is {variant!r}'s")
        out[Arm(known[base].experiment, known[base].fitness, variant)] = setting
    if not out:
        raise ConfigError("variants", f"{folder} has no <arm>+<variant>.json file")
    return out


def _load(path: Path, arm: str, preset: str) -> ArmSetting:
    where = f"settings {path}"
    if not path.is_file():
        raise ConfigError(where, f"missing: every arm run with --settings needs its file ({arm}.json)")
    raw = path.read_bytes()[: MAX_BYTES + 1]
    if len(raw) > MAX_BYTES:
        raise ConfigError(where, f"is larger than a settings file may be ({MAX_BYTES} bytes)")
    try:
        doc = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, ValueError) as exc:
        raise ConfigError(where, f"not valid JSON ({exc})") from None
    if not isinstance(doc, dict):
        raise ConfigError(where, f"must be a JSON object, got {type(doc).__name__}")
    if doc.get("arm", arm) != arm:
        raise ConfigError(f"{where}: arm", f"is {shown(doc['arm'])}, but the file is {arm}'s")
    overrides = doc.get("overrides")
    if not isinstance(overrides, dict):
        raise ConfigError(f"{where}: overrides", f"must be a JSON object of preset overrides, got {shown(overrides)}")
    setting = doc.get("setting", "")
    if not isinstance(setting, str):
        raise ConfigError(f"{where}: setting", f"must be a name, got {shown(setting)}")
    try:
        resolve(preset, overrides)
    except ConfigError as exc:
        raise ConfigError(f"{where}: {exc.field}", exc.message) from None
    return ArmSetting(arm, setting, dict(overrides), str(path))
