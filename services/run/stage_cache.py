"""The stage cache's key: what fixes every bit of a stage's outcome (SPEC §6), hashed.

A stage's champion, history and held-out result follow from the run's seed, the stage's plan (its name,
fitness, budget, episode length, strategy, layouts, collision weight), the frozen champions it trains
with, the world, and the code. Two runs whose stage has the same key evolve the same stage bit for bit (its
genomes, history and held-out result; a copied champion keeps the provenance of the run that evolved it),
so the second takes the first's from the store (``Checkpoint.cached``) instead of evolving it again:
composite-F1's leaves are composite-F2's of the same seed, and an ablation that changes only the
arbitrator's stage evolves no leaf.
"""

from __future__ import annotations

import functools
import hashlib
import json
import platform
from dataclasses import asdict
from pathlib import Path

from services.run.experiment import StagePlan
from worker.controllers.artefact import Artefact
from worker.sim.config import WorldConfig

CODE = ("worker", "services/es", "services/run")
"""The code an evolved bit can depend on: the world, the controllers, the strategies, the pipeline. Its
digest is part of every key, so a store never hands out a stage that other code evolved (a change of a
comment costs a stage evolved again; a change that alters a bit can never slip through)."""
ROOT = Path(__file__).resolve().parents[2]


@functools.cache
def code_digest() -> str:
    """SHA-256 of every Python file of ``CODE``, by path and content, and of the machine's architecture
    (the portable math promises the same bits on x86-64, not across architectures)."""
    h = hashlib.sha256(platform.machine().encode())
    for folder in CODE:
        paths = sorted((ROOT / folder).rglob("*.py"))
        if not paths:  # a key without the code would hand out stages other code evolved
            raise RuntimeError(f"the stage cache cannot find the code of {ROOT / folder}")
        for path in paths:
            h.update(path.relative_to(ROOT).as_posix().encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()


def behaviour(artefact: Artefact) -> dict:
    """An artefact's document without its provenance, at every depth: what a controller does, not where
    it came from (the same leaf evolved in two runs has two run ids)."""
    doc = artefact.to_dict()

    def strip(d: dict) -> dict:
        d = {k: v for k, v in d.items() if k != "provenance"}
        if "children" in d:
            d["children"] = [strip(c) for c in d["children"]]
        return d

    return strip(doc)


def stage_key(seed: int, plan: StagePlan, frozen: dict[str, Artefact], world: WorldConfig, software: dict) -> str:
    """SHA-256 of the canonical JSON of everything a stage's outcome depends on."""
    content = {
        "code": code_digest(),
        "seed": seed,
        "plan": asdict(plan),
        "frozen": {name: behaviour(frozen[name]) for name in plan.needs},
        "world": asdict(world),
        "software": software,
    }
    text = json.dumps(content, sort_keys=True, separators=(",", ":"), allow_nan=False, default=_plain)
    return hashlib.sha256(text.encode()).hexdigest()


def _plain(value):
    """Tuples and numpy scalars of a config, as JSON."""
    if hasattr(value, "tolist"):
        return value.tolist()
    raise TypeError(f"{type(value).__name__} has no canonical JSON form")
