"""Ship a finished comparison's champions as the repository's reference champions.

    python -m services.experiments.paper_comparison.ship COMPARISON CHAMPIONS --history FOLDER [--drop ARM ...]

COMPARISON is a comparison's folder whose report is written: its ``champions/`` holds every trial's champion
(``<arm>/trial-<k>.json``, listed in ``<arm>/index.json``), each arm's best trial by held-out fitness
(``<arm>.json``) and ``index.json``. CHAMPIONS (``docs/results/small/champions``) receives them:

- the protocol's arms at its top, where ``swarmevo champions import --shipped`` takes them;
- an ablation's variants (``summary.json``'s ``arm_kinds[..].variant_of``) under ``ablation/``, laid out the
  same way, so that importing the shipped champions does not take a variant for its arm;
- each ``index.json`` names the comparison's README by its path in the repository.

What CHAMPIONS held before is moved to ``--history`` (a new folder beside it, on the same file system), so
nothing shipped earlier is overwritten. An arm shipped now that the comparison did not run is refused unless
``--drop`` names it: it would leave the shipped champions for the history folder.

Every file is read and checked first (each trial's artefact loads and has the digest its index records, each
arm's file is the trial its index names), only the files the indexes list are copied, and nothing is moved
when a check fails. A failure while moving puts the earlier champions back.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import shutil
import sys
from dataclasses import dataclass
from pathlib import Path

from services.run.references import shipped_files
from worker.controllers import artefact as artefacts
from worker.errors import ArtefactError, SwarmEvoError

ROOT = Path(__file__).resolve().parents[3]
INDEX = "index.json"
ABLATION = "ablation"


class ShipError(SwarmEvoError, ValueError):
    """A comparison folder that cannot be shipped, or a shipment that failed, and why."""


@dataclass(frozen=True)
class Shipment:
    arms: tuple[str, ...]
    variants: tuple[str, ...]
    dropped: tuple[str, ...]
    files: int


@dataclass(frozen=True)
class _Arm:
    name: str
    entry: dict
    trials: dict
    """Its index.json: trial name → entry, each naming its file and digest."""
    variant: bool
    """An ablation's variant of another arm (the summary's ``arm_kinds[..].variant_of``)."""


def ship(comparison: Path, champions: Path, history: Path, drop: tuple[str, ...] = ()) -> Shipment:
    source = comparison / "champions"
    arms = _read(comparison, source)
    ours = tuple(a for a in arms if not a.variant)
    variants = tuple(a for a in arms if a.variant)
    staged = champions.parent / f".{champions.name}.shipping"
    dropped = _check_places(champions, history, (champions, source, staged), {a.name for a in ours}, drop)
    report = _repository_path(comparison / "README.md")
    shutil.rmtree(staged, ignore_errors=True)
    try:
        for group, folder in ((ours, staged), (variants, staged / ABLATION)):
            _stage(group, source, folder, report)
        _swap(champions, staged, history)
    except OSError as exc:
        raise ShipError(f"shipping into {champions} failed ({exc}); {champions} is as it was") from None
    finally:
        shutil.rmtree(staged, ignore_errors=True)
    files = sum(1 for p in champions.rglob("*.json") if p.name != INDEX)
    return Shipment(tuple(a.name for a in ours), tuple(a.name for a in variants), dropped, files)


def _stage(group: tuple[_Arm, ...], source: Path, folder: Path, report: str) -> None:
    if not group:
        return
    folder.mkdir(parents=True)
    for arm in group:
        (folder / arm.name).mkdir()
        for entry in arm.trials.values():
            shutil.copyfile(source / arm.name / entry["file"], folder / arm.name / entry["file"])
        shutil.copyfile(source / arm.name / INDEX, folder / arm.name / INDEX)
        shutil.copyfile(source / f"{arm.name}.json", folder / f"{arm.name}.json")
    entries = {a.name: {**a.entry, "file": f"{a.name}.json", "report": report} for a in group}
    (folder / INDEX).write_text(json.dumps(entries, indent=2) + "\n")


def _swap(champions: Path, staged: Path, history: Path) -> None:
    """The staged folder becomes CHAMPIONS and the old one HISTORY; if the second rename fails, the first is
    undone."""
    if not champions.exists():
        staged.rename(champions)
        return
    history.parent.mkdir(parents=True, exist_ok=True)
    champions.rename(history)
    try:
        staged.rename(champions)
    except OSError:
        history.rename(champions)
        raise


def _check_places(champions: Path, history: Path, involved, shipping: set[str], drop: tuple[str, ...]):
    """History is a new folder on CHAMPIONS' file system, inside none of the ``involved`` folders; the arms
    CHAMPIONS holds now and the comparison lacks are named by ``drop``. Returns those arms."""
    if history.exists():
        raise ShipError(f"{history} exists already: name a new folder for what {champions} holds now")
    where = history.resolve()
    for folder in involved:
        if where.is_relative_to(folder.resolve()):
            raise ShipError(f"the history folder {history} lies inside {folder}: name one beside it")
    if champions.exists():
        parent = next(p for p in where.parents if p.exists())
        if parent.stat().st_dev != champions.stat().st_dev:
            raise ShipError(f"the history folder {history} is on another file system than {champions}")
    shipped_now = [p.stem for p in shipped_files(champions)]
    unknown = sorted(set(drop) - set(shipped_now))
    if unknown:
        raise ShipError(f"--drop names {', '.join(unknown)}, which {champions} does not ship")
    missing = tuple(a for a in shipped_now if a not in shipping and a not in drop)
    if missing:
        raise ShipError(
            f"{champions} ships {', '.join(missing)}, which the comparison did not run: they would be left to "
            f"the history folder; say so with --drop {' --drop '.join(missing)}"
        )
    return tuple(d for d in drop if d not in shipping)


def _read(comparison: Path, source: Path) -> tuple[_Arm, ...]:
    """The comparison's arms, once every file their indexes name is checked."""
    summary = _json(comparison / "summary.json")
    kinds = summary.get("arm_kinds")
    if not isinstance(kinds, dict) or not all(isinstance(k, dict) for k in kinds.values()):
        raise ShipError(f"{comparison / 'summary.json'}: no arm_kinds (not a comparison's report, or one too old)")
    if not (comparison / "README.md").is_file():
        raise ShipError(f"{comparison / 'README.md'} is missing: is the comparison's report written?")
    index = _json(source / INDEX)
    if not index:
        raise ShipError(f"{source / INDEX}: names no arm")
    return tuple(_arm(source, name, entry, kinds) for name, entry in index.items())


def _arm(source: Path, name: str, entry, kinds: dict) -> _Arm:
    where = f"{source / INDEX}: {name!r}"
    if name not in kinds:
        raise ShipError(f"{where} is not one of the comparison's arms ({', '.join(kinds)})")
    if not isinstance(entry, dict) or not isinstance(entry.get("trial"), int):
        raise ShipError(f"{where} must be an object naming its best trial ('trial': a number)")
    trials = _json(source / name / INDEX)
    for trial, t in trials.items():
        named = f"{source / name / INDEX}: {trial!r}"
        if (
            not isinstance(t, dict)
            or not isinstance(t.get("file"), str)
            or not isinstance(t.get("artefact_sha256"), str)
        ):
            raise ShipError(f"{named} must be an object naming its file and its artefact_sha256")
        if Path(t["file"]).name != t["file"]:
            raise ShipError(f"{named}: its file {t['file']!r} must lie in the arm's folder")
        _checked(source / name / t["file"], t["artefact_sha256"], named)
    best = trials.get(f"trial-{entry['trial']}")
    if best is None:
        raise ShipError(f"{where} names trial {entry['trial']}, which {source / name / INDEX} does not list")
    _checked(source / f"{name}.json", best["artefact_sha256"], f"{name}'s best trial, trial {entry['trial']}")
    return _Arm(name, entry, trials, variant=bool(kinds[name].get("variant_of")))


def _checked(path: Path, sha256: str, named: str) -> None:
    try:
        artefacts.load(path)
    except (ArtefactError, OSError) as exc:
        raise ShipError(f"{path} ({named}): {exc}") from None
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    if digest != sha256:
        raise ShipError(f"{path} ({named}): its digest is {digest[:12]}…, its index records {sha256[:12]}…")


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
    parser.add_argument(
        "--drop", action="append", default=[], metavar="ARM", help="an arm CHAMPIONS ships that the comparison lacks"
    )
    args = parser.parse_args(argv)
    try:
        done = ship(args.comparison, args.champions, args.history, tuple(args.drop))
    except ShipError as exc:
        print(f"ship: {exc}", file=sys.stderr)
        return 2
    print(
        f"{args.champions}: {len(done.arms)} arms ({', '.join(done.arms)}), {len(done.variants)} variants under "
        f"{ABLATION}/, {done.files} artefacts"
        + (f"; {', '.join(done.dropped)} left to {args.history} alone" if done.dropped else "")
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
