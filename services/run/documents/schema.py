"""The JSON Schema of an experiment document, built from the same names and bounds parse.py checks, served at
``/api/v1/schemas/experiment`` and checked in as ``experiments/schema.json`` (a test keeps them equal).

The schema gives editors completion and a first check; parse.py stays the authority (it also checks what a
schema cannot say: names that refer to other nodes, cycles, whether the world's objects can be placed).

    python -m services.run.documents.schema > experiments/schema.json
"""

from __future__ import annotations

import json
from dataclasses import fields

from services.es.strategy import STRATEGY_NAMES
from services.run.documents.model import ARBITRATOR, DRIVES, FORMAT, LEAF
from services.run.documents.parse import (
    COUNTS,
    DOCUMENT_NAME,
    EVOLUTION_BOUNDS,
    GRIPPER,
    LEAF_TASKS,
    MAX_DEPTH,
    MAX_HIDDEN,
    NAME,
    SINGLE_TASKS,
    WORLD_FIELDS,
    WORLD_INT_MAX,
)
from services.run.presets import OVERRIDES, PRESETS
from worker.fitness import ACCOUNTING, FITNESS
from worker.sim.config import WorldConfig
from worker.sim.observation import OBSERVATION_NAMES

ID = "https://swarmevo.invalid/schemas/experiment/1"


def _world() -> dict:
    props = {}
    default = WorldConfig()
    for f in fields(WorldConfig):
        value = getattr(default, f.name)
        if isinstance(value, tuple):
            props[f.name] = {
                "type": "array",
                "items": {"type": "number"},
                "minItems": len(value),
                "maxItems": len(value),
                "default": list(value),
            }
        elif isinstance(value, bool):
            props[f.name] = {"type": "boolean", "default": value}
        elif isinstance(value, int):
            props[f.name] = {
                "type": "integer",
                "minimum": 0,
                "maximum": WORLD_INT_MAX.get(f.name, 1_000_000),
                "default": value,
            }
        else:
            props[f.name] = {"type": "number", "default": value}
    assert set(props) == set(WORLD_FIELDS)
    return {
        "type": "object",
        "description": "WorldConfig fields that differ from the defaults (worker/sim/config.py)",
        "properties": props,
        "additionalProperties": False,
    }


def _evolution() -> dict:
    props = {k: {"type": "integer", "minimum": lo, "maximum": hi} for k, (lo, hi) in EVOLUTION_BOUNDS.items()}
    props["strategy"] = {"enum": list(STRATEGY_NAMES)}
    props["common_layouts"] = {"type": "boolean"}
    return {
        "type": "object",
        "description": "this node's budget; what is left out is the preset's for its role",
        "properties": props,
        "additionalProperties": False,
    }


def _fitness() -> dict:
    terms = {"enum": list(FITNESS)}
    lo, hi = OVERRIDES["collision_weight"]
    weighted = {
        "type": "object",
        "required": ["sum"],
        "additionalProperties": False,
        "properties": {
            "sum": {
                "type": "object",
                "minProperties": 1,
                "additionalProperties": False,
                "description": "Σ weight·term over what the world counts",
                "properties": {t: {"type": "number"} for t in ACCOUNTING},
            }
        },
    }
    return {
        "oneOf": [
            terms,
            weighted,
            {
                "type": "object",
                "required": ["term"],
                "additionalProperties": False,
                "properties": {
                    "term": terms,
                    "collision_weight": {
                        "type": "number",
                        "minimum": lo,
                        "maximum": hi,
                        "description": "w of F_ex only",
                    },
                },
                "if": {"properties": {"term": {"not": {"const": "F_ex"}}}},
                "then": {"not": {"required": ["collision_weight"]}},
            },
        ]
    }


def experiment_schema() -> dict:
    node_common = {
        "name": {"type": "string", "pattern": f"^{NAME.pattern}$"},
        "fitness": {"$ref": "#/$defs/fitness"},
        "evolution": {"$ref": "#/$defs/evolution"},
    }
    leaf = {
        "type": "object",
        "required": ["name", "kind", "fitness", "network"],
        "additionalProperties": False,
        "properties": {
            **node_common,
            "kind": {"const": LEAF},
            "task": {
                "enum": [*LEAF_TASKS, *SINGLE_TASKS],
                "description": "what the leaf does (its outputs, "
                "gripper and subtask; single-a or single-b for a tree of one leaf); default: its name",
            },
            "network": {
                "type": "object",
                "required": ["inputs", "hidden"],
                "additionalProperties": False,
                "properties": {
                    "inputs": {
                        "type": "array",
                        "minItems": 1,
                        "uniqueItems": True,
                        "items": {"enum": list(OBSERVATION_NAMES)},
                    },
                    "hidden": {"type": "integer", "minimum": 1, "maximum": MAX_HIDDEN},
                    "outputs": {"enum": [2, 3]},
                },
            },
            "gripper": {"enum": list(GRIPPER)},
            "training": {"$ref": "#/$defs/training"},
        },
    }
    arbitrator = {
        "type": "object",
        "required": ["name", "kind", "fitness", "children"],
        "additionalProperties": False,
        "properties": {
            **node_common,
            "kind": {"const": ARBITRATOR},
            "network": {
                "type": "object",
                "additionalProperties": False,
                "properties": {
                    "inputs": {
                        "type": "array",
                        "items": {"type": "string"},
                        "description": f"{list(COUNTS)} and prev_out0 … one per child",
                    },
                    "hidden": {"type": "integer", "minimum": 1, "maximum": MAX_HIDDEN},
                    "outputs": {"type": "integer", "minimum": 2},
                },
            },
            "children": {"type": "array", "minItems": 2, "items": {"$ref": "#/$defs/node"}},
            "training": {"$ref": "#/$defs/training"},
        },
    }
    training = {
        "type": "object",
        "additionalProperties": False,
        "description": "when the candidate drives while it is trained; elsewhere the champion of ``otherwise`` drives",
        "properties": {
            "drives": {"enum": list(DRIVES)},
            "otherwise": {"type": "string", "pattern": f"^{NAME.pattern}$"},
        },
    }
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "$id": ID,
        "title": "swarmevo experiment document",
        "type": "object",
        "required": ["format", "tree"],
        "additionalProperties": False,
        "description": f"An experiment as one document; trees nest at most {MAX_DEPTH} levels deep.",
        "properties": {
            "format": {"const": FORMAT},
            "name": {"type": "string", "pattern": f"^{DOCUMENT_NAME.pattern}$"},
            "description": {"type": "string", "maxLength": 10_000},
            "seed": {"type": "integer", "minimum": 0, "maximum": 2**63 - 1},
            "preset": {"enum": list(PRESETS)},
            "world": {"$ref": "#/$defs/world"},
            "tree": {"$ref": "#/$defs/node"},
        },
        "$defs": {
            "node": {"oneOf": [{"$ref": "#/$defs/leaf"}, {"$ref": "#/$defs/arbitrator"}]},
            "leaf": leaf,
            "arbitrator": arbitrator,
            "training": training,
            "fitness": _fitness(),
            "evolution": _evolution(),
            "world": _world(),
        },
    }


def schema_text() -> str:
    return json.dumps(experiment_schema(), indent=2, ensure_ascii=False) + "\n"


if __name__ == "__main__":
    print(schema_text(), end="")
