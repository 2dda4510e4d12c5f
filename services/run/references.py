"""Reference champions: controllers evolved elsewhere (the shipped ones of the paper comparison), imported
into a database as the one champion of a finished run, so that they are listed, replayed and downloaded like
the database's own.

Each file is read and validated as every artefact is (``artefact.load``: a malformed file, or one made for
other sensors, is refused with the reason). Where it comes from is kept in its run's ``spec["reference"]``:
the file, the preset with its overrides and the trial from the artefact's provenance, and, when a
``index.json`` written by the comparison lies beside the file, the number of trials and the report. The
run's id is derived from the artefact's digest, so importing the same file again changes nothing.
"""

from __future__ import annotations

import json
import math
import uuid
from dataclasses import dataclass
from pathlib import Path

from services.run.experiment import STAGE_FITNESS as STAGE_FITNESS_OF
from services.run.presets import resolve
from storage.codecs import artefact_sha256
from storage.records import ChampionRecord
from storage.repository import NewChampion
from worker.controllers import artefact as artefacts
from worker.errors import ArtefactError, ConfigError
from worker.fitness import SUM_PREFIX, fitness_function
from worker.names import FINAL_FITNESS, PRESET_NAMES, Experiment, PresetName, Stage

STAGE_FITNESS = tuple(STAGE_FITNESS_OF.values())

SHIPPED = Path(__file__).resolve().parents[2] / "docs" / "results" / PresetName.SMALL / "champions"
"""The comparison's shipped champions in a checkout (absent from an installed package)."""
INDEX = "index.json"
_NAMESPACE = uuid.UUID("6f1c54b2-8d3e-4c1a-9a57-3c1f2a0d9e11")


@dataclass(frozen=True)
class Imported:
    path: Path
    champion: ChampionRecord
    created: bool


def shipped_files(folder: Path = SHIPPED) -> list[Path]:
    """The artefacts of a champions folder (every ``*.json`` but its index), in name order."""
    if not folder.is_dir():
        return []
    return sorted(p for p in folder.glob("*.json") if p.name != INDEX)


def import_champions(repo, paths: list[Path]) -> list[Imported]:
    """Import every file of ``paths``; all are read and checked before the first is imported."""
    loaded = []
    for path in paths:
        try:
            artefact = artefacts.load(path)
        except ArtefactError as exc:  # the same error, naming the file among several
            raise type(exc)(exc.field, exc.message if str(path) in exc.message else f"{path}: {exc.message}") from None
        if artefact.kind != Experiment.COMPOSITE and artefact.task not in (Stage.SINGLE_A, Stage.SINGLE_B):
            raise ArtefactError(
                "task",
                f"{path}: a {artefact.task} network is a part of a composite controller, not a champion of an arm",
            )
        _check_provenance(Path(path), artefact.provenance or {})
        loaded.append((Path(path), artefact))
    return [_import(repo, path, artefact) for path, artefact in loaded]


def _check_provenance(path: Path, prov: dict) -> None:
    """Every provenance field the import stores has its type and a known name; else one ArtefactError that
    names the file and the field (a string seed once imported fine and then broke every list route)."""

    def bad(field: str, message: str):
        raise ArtefactError(f"provenance.{field}", f"{path}: {message}")

    experiment = prov.get("experiment", {})
    if not isinstance(experiment, dict):
        bad("experiment", "must be a JSON object")
    fitness = experiment.get("fitness")
    if fitness is not None and fitness not in FINAL_FITNESS:
        bad("experiment.fitness", f"must be one of {list(FINAL_FITNESS)}")
    preset = experiment.get("preset")
    if preset is not None and preset not in PRESET_NAMES:
        bad("experiment.preset", f"must be one of {list(PRESET_NAMES)}")
    seed = experiment.get("seed")
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**63):
        bad("experiment.seed", "must be a non-negative integer below 2**63")
    overrides = experiment.get("overrides", {})
    if overrides is not None:
        if not isinstance(overrides, dict):
            bad("experiment.overrides", "must be a JSON object")
        try:
            resolve(preset or PresetName.SMALL, overrides)
        except ConfigError as exc:
            bad(f"experiment.{exc.field}", exc.message)
    named = prov.get("fitness_function")
    if named is not None and named not in (*FINAL_FITNESS, *STAGE_FITNESS):
        try:  # a weighted sum (a document's node, or F2 with another bootstrapping weight) is a fitness too
            if not isinstance(named, str) or not named.startswith(SUM_PREFIX):
                raise ValueError
            fitness_function(named)
        except (ValueError, TypeError):
            bad(
                "fitness_function",
                f"must be one of {[*FINAL_FITNESS, *STAGE_FITNESS]} or a weighted sum ({SUM_PREFIX}term=weight,…)",
            )
    heldout = prov.get("heldout", {})
    if heldout is not None:
        if not isinstance(heldout, dict):
            bad("heldout", "must be a JSON object")
        value = heldout.get("fitness")
        if value is not None and (
            isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value)
        ):
            bad("heldout.fitness", "must be a finite number")
    value = prov.get("fitness")
    if value is not None and (
        isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value)
    ):
        bad("fitness", "must be a finite number")
    if prov.get("run_id") is not None and not isinstance(prov["run_id"], str):
        bad("run_id", "must be a string")


def _import(repo, path: Path, artefact) -> Imported:
    doc = artefact.to_json()
    sha = artefact_sha256(doc)
    prov = artefact.provenance or {}
    experiment = dict(prov.get("experiment") or {})
    kind = Experiment.COMPOSITE if artefact.kind == Experiment.COMPOSITE else artefact.task
    heldout = dict(prov.get("heldout") or {})
    fitness = experiment.get("fitness") or prov.get("fitness_function") or ""
    overrides = experiment.get("overrides") or {}
    reference = {
        "file": path.name,
        "preset": experiment.get("preset"),
        "seed": experiment.get("seed"),
        "overrides": overrides,
        "source_run": prov.get("run_id"),
        **_index_entry(path),
    }
    spec = {
        "experiment": kind,
        "fitness": fitness,
        "preset": experiment.get("preset") or "unknown",
        "seed": experiment.get("seed", 0),
        "overrides": overrides,
        "reference": reference,
    }
    name = f"reference {kind}-{fitness}" + (f" ({reference['preset']} preset)" if reference["preset"] else "")
    scored = prov.get("fitness_function") or fitness
    label = scored if scored.startswith(SUM_PREFIX) else fitness  # a sum is never ranked as the paper's F2
    champion = NewChampion(
        artefact.task,
        kind,
        scored,
        label,
        float(heldout.get("fitness", prov.get("fitness", 0.0)) or 0.0),
        heldout,
        sha,
        doc,
    )
    record, created = repo.import_champion(str(uuid.uuid5(_NAMESPACE, sha)), name, spec, champion)
    return Imported(path, record, created)


def _index_entry(path: Path) -> dict:
    """What the comparison's ``index.json`` beside ``path`` says of it: trial, trials, report (or nothing)."""
    index = path.parent / INDEX
    try:
        entries = json.loads(index.read_text())
    except (OSError, ValueError):
        return {}
    if not isinstance(entries, dict):
        return {}
    entry = next(
        (
            e
            for e in entries.values()
            if isinstance(e, dict) and isinstance(e.get("file"), str) and e["file"].endswith(path.name)
        ),
        None,
    )
    if entry is None:
        return {}
    # an index is untrusted too: only fields of the expected type and size are kept
    kept = {k: entry[k] for k in ("arm", "report") if isinstance(entry.get(k), str) and len(entry[k]) <= 200}
    kept.update(
        {
            k: entry[k]
            for k in ("trial", "trials")
            if isinstance(entry.get(k), int) and not isinstance(entry[k], bool) and 0 <= entry[k] < 10**6
        }
    )
    return kept
