"""The stage cache's key: what fixes every bit of a stage's outcome (SPEC §6), hashed.

A stage's champion, history and held-out result follow from the run's seed, the stage's plan (its name,
fitness, budget, episode length, strategy, layouts, collision weight), the frozen champions it trains
with, the world, and the code. Two runs whose stage has the same key evolve the same stage bit for bit,
so the second takes the first's from the store (``Checkpoint.cached``) instead of evolving it again:
composite-F1's leaves are composite-F2's of the same seed, and an ablation that changes only the
arbitrator's stage evolves no leaf.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict

from services.run.experiment import StagePlan
from worker.controllers.artefact import Artefact
from worker.sim.config import WorldConfig

EPOCH = 1
"""Raised by any change that alters an evolved bit (the golden evolutions in tests/services say so), so that
no store hands out a stage the code would no longer evolve."""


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


def stage_key(seed: int, plan: StagePlan, frozen: dict[str, Artefact], world: WorldConfig,
              software: dict) -> str:
    """SHA-256 of the canonical JSON of everything a stage's outcome depends on."""
    content = {
        "epoch": EPOCH,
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
