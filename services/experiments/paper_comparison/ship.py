"""Ship a finished comparison's champions as the repository's reference champions.

    python -m services.experiments.paper_comparison.ship COMPARISON CHAMPIONS --history FOLDER

COMPARISON is a comparison's folder whose report is written: its ``champions/`` holds every trial's champion
(``<arm>/trial-<k>.json``, listed in ``<arm>/index.json``), each arm's best trial by held-out fitness
(``<arm>.json``) and ``index.json``. CHAMPIONS (``docs/results/small/champions``) receives them:

- the protocol's arms at its top, where ``swarmevo champions import --shipped`` takes them;
- an ablation's variants (``summary.json``'s ``arm_kinds[..].variant_of``) under ``ablation/``, laid out the
  same way, so that importing the shipped champions does not take a variant for its arm;
- each ``index.json`` names the comparison's README by its path in the repository.

What CHAMPIONS held before is moved to ``--history`` (a folder that must not exist yet), so nothing shipped
earlier is overwritten. Every file is read and checked first (each artefact loads, each trial's file has the
digest its index records, each arm's file is one of its trials), and nothing is moved when one fails.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import shutil
import sys
from dataclasses import dataclass
from pathlib import Path

from worker.controllers import artefact as artefacts
from worker.errors import ArtefactError

ROOT = Path(__file__).resolve().parents[3]
INDEX = "index.json"
ABLATION = "ablation"


class ShipError(ValueError):
    """A comparison folder that cannot be shipped, and why."""


@dataclass(frozen=True)
class Shipment:
    arms: tuple[str, ...]
    variants: tuple[str, ...]
    files: int


def ship(comparison: Path, champions: Path, history: Path) -> Shipment:
    source = comparison / "champions"
    index, variant_of = _read(comparison, source)
    if history.exists():
        raise ShipError(f"{history} exists already: name a new folder for what {champions} holds now")
    variants = tuple(a for a in index if variant_of.get(a))
    arms = tuple(a for a in index if a not in variants)
    report = _repository_path(comparison / "README.md")
    staged = champions.parent / f".{champions.name}.shipping"
    shutil.rmtree(staged, ignore_errors=True)
    try:
        for names, folder in ((arms, staged), (variants, staged / ABLATION)):
            if not names:
                continue
            folder.mkdir(parents=True)
            for arm in names:
                shutil.copytree(source / arm, folder / arm)
                shutil.copyfile(source / f"{arm}.json", folder / f"{arm}.json")
            entries = {a: {**index[a], "file": f"{a}.json", "report": report} for a in names}
            (folder / INDEX).write_text(json.dumps(entries, indent=2) + "\n")
        if champions.exists():
            history.parent.mkdir(parents=True, exist_ok=True)
            champions.rename(history)
        staged.rename(champions)
    finally:
        shutil.rmtree(staged, ignore_errors=True)
    files = sum(1 for p in champions.rglob("*.json") if p.name != INDEX)
    return Shipment(arms, variants, files)


def _read(comparison: Path, source: Path) -> tuple[dict, dict]:
    """The comparison's index of arms and which arms are variants, once every file it names is checked."""
    summary = _json(comparison / "summary.json")
    kinds = summary.get("arm_kinds")
    if not isinstance(kinds, dict):
        raise ShipError(f"{comparison / 'summary.json'}: no arm_kinds (not a comparison's report, or one too old)")
    index = _json(source / INDEX)
    if not index:
        raise ShipError(f"{source / INDEX}: names no arm")
    for arm in index:
        if arm not in kinds:
            raise ShipError(f"{source / INDEX}: arm {arm!r} is not one of the comparison's ({', '.join(kinds)})")
        trials = _json(source / arm / INDEX)
        digests = set()
        for name, entry in trials.items():
            path = source / arm / str(entry.get("file", ""))
            digests.add(_checked(path, entry.get("artefact_sha256"), f"{source / arm / INDEX}: {name}"))
        if _checked(source / f"{arm}.json", None, arm) not in digests:
            raise ShipError(f"{source / arm}.json is none of {arm}'s trials' champions in {source / arm / INDEX}")
    return index, {a: (k or {}).get("variant_of") for a, k in kinds.items()}


def _checked(path: Path, sha256: str | None, named: str) -> str:
    try:
        artefacts.load(path)
    except (ArtefactError, OSError) as exc:
        raise ShipError(f"{path} ({named}): {exc}") from None
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    if sha256 is not None and digest != sha256:
        raise ShipError(f"{path} ({named}): its digest is {digest[:12]}…, its index records {str(sha256)[:12]}…")
    return digest


def _json(path: Path) -> dict:
    try:
        value = json.loads(path.read_text())
    except FileNotFoundError:
        raise ShipError(f"{path} is missing: is the comparison's report written?") from None
    except (OSError, ValueError) as exc:
        raise ShipError(f"{path}: {exc}") from None
    if not isinstance(value, dict):
        raise ShipError(f"{path}: not a JSON object")
    return value


def _repository_path(path: Path) -> str:
    resolved = path.resolve()
    return str(resolved.relative_to(ROOT)) if resolved.is_relative_to(ROOT) else str(resolved)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m services.experiments.paper_comparison.ship", description=__doc__)
    parser.add_argument("comparison", type=Path, help="a comparison's folder, its report written")
    parser.add_argument("champions", type=Path, help="where the champions go (docs/results/small/champions)")
    parser.add_argument("--history", type=Path, required=True, help="a new folder for what CHAMPIONS holds now")
    args = parser.parse_args(argv)
    try:
        done = ship(args.comparison, args.champions, args.history)
    except ShipError as exc:
        print(f"ship: {exc}", file=sys.stderr)
        return 2
    print(
        f"{args.champions}: {len(done.arms)} arms ({', '.join(done.arms)}), {len(done.variants)} variants "
        f"under {ABLATION}/, {done.files} artefacts"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
