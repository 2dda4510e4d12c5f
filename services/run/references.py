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
import uuid
from dataclasses import dataclass
from pathlib import Path

from services.run.checkpoint import artefact_sha
from storage.records import ChampionRecord
from storage.repository import NewChampion
from worker.controllers import artefact as artefacts
from worker.errors import ArtefactError
from worker.names import Experiment, PresetName, Stage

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
            raise ArtefactError("task", f"{path}: a {artefact.task} network is a part of a composite controller, "
                                "not a champion of an arm")
        loaded.append((Path(path), artefact))
    return [_import(repo, path, artefact) for path, artefact in loaded]


def _import(repo, path: Path, artefact) -> Imported:
    doc = artefact.to_json()
    sha = artefact_sha(doc)
    prov = artefact.provenance or {}
    experiment = dict(prov.get("experiment") or {})
    kind = Experiment.COMPOSITE if artefact.kind == Experiment.COMPOSITE else artefact.task
    heldout = dict(prov.get("heldout") or {})
    fitness = experiment.get("fitness") or prov.get("fitness_function") or ""
    overrides = experiment.get("overrides") or {}
    reference = {"file": path.name, "preset": experiment.get("preset"), "seed": experiment.get("seed"),
                 "overrides": overrides, "source_run": prov.get("run_id"), **_index_entry(path)}
    spec = {"experiment": kind, "fitness": fitness, "preset": experiment.get("preset") or "unknown",
            "seed": experiment.get("seed", 0), "overrides": overrides, "reference": reference}
    name = f"reference {kind}-{fitness}" + (f" ({reference['preset']} preset)" if reference["preset"] else "")
    champion = NewChampion(artefact.task, kind, prov.get("fitness_function") or fitness, fitness,
                           float(heldout.get("fitness", prov.get("fitness", 0.0)) or 0.0), heldout, sha, doc)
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
    entry = next((e for e in entries.values() if isinstance(e, dict) and e.get("file", "").endswith(path.name)), None)
    if entry is None:
        return {}
    return {k: entry[k] for k in ("arm", "trial", "trials", "report") if k in entry}
