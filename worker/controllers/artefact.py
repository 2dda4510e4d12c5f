"""Controller artefacts, the JSON documents of SPEC §8 (format ``swarmevo.controller/1``).

Loading validates everything a simulation relies on and names the offending field on failure:
the format tag, the kind, the task, the input list, the sizes, the genome (length, finite, in [−1, 1]),
σ, and each child of a composite, recursively.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from worker.controllers.elman import ElmanShape
from worker.controllers.tasks import PRIMITIVES, TASKS, allocation_inputs
from worker.errors import ArtefactError, ConfigError, SensorVersionError
from worker.names import Experiment, Stage
from worker.sim.config import WorldConfig, replace_config
from worker.sim.observation import OBSERVATION_NAMES

FORMAT = "swarmevo.controller/1"
MAX_BYTES = 16 * 1024 * 1024
"""Largest artefact file read (a paper-sized composite is about 20 KB)."""
SENSORS = 2
"""The SPEC version of the observation a controller was evolved on. v2 counts the held resource and squashes
counts by tanh (SPEC §2), so a v1 network reads other numbers than it was evolved on; SPEC §8's format
is unchanged, and this field, absent from every v1 artefact, tells them apart."""
KINDS = ("elman", Experiment.COMPOSITE)
MAX_DEPTH = 8


@dataclass(frozen=True)
class Artefact:
    kind: str
    task: str
    inputs: tuple[str, ...]
    hidden: int
    outputs: int
    genome: np.ndarray = field(compare=False)
    sigma: float
    children: tuple[Artefact, ...] = ()
    provenance: dict[str, Any] = field(default_factory=dict, compare=False)

    @property
    def shape(self) -> ElmanShape:
        return ElmanShape(len(self.inputs), self.hidden, self.outputs)

    def to_dict(self) -> dict[str, Any]:
        doc: dict[str, Any] = {
            "format": FORMAT,
            "sensors": SENSORS,
            "kind": self.kind,
            "task": self.task,
            "inputs": list(self.inputs),
            "hidden": self.hidden,
            "outputs": self.outputs,
            "genome": [float(g) for g in self.genome],
            "sigma": float(self.sigma),
        }
        if self.kind == Experiment.COMPOSITE:
            doc["children"] = [c.to_dict() for c in self.children]
        doc["provenance"] = self.provenance
        return doc

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), allow_nan=False, separators=(",", ":"))

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Artefact) and self.to_dict() == other.to_dict()

    __hash__ = None  # type: ignore[assignment]


def elman_artefact(
    task: str,
    genome: np.ndarray,
    sigma: float,
    provenance: dict | None = None,
    hidden: int | None = None,
    inputs: tuple[str, ...] | None = None,
) -> Artefact:
    spec = TASKS[task]
    return from_dict(
        {
            "format": FORMAT,
            "sensors": SENSORS,
            "kind": "elman",
            "task": task,
            "inputs": list(inputs if inputs is not None else spec.inputs),
            "hidden": hidden if hidden is not None else spec.hidden,
            "outputs": spec.outputs,
            "genome": [float(g) for g in genome],
            "sigma": float(sigma),
            "provenance": provenance or {},
        }
    )


def composite_artefact(
    genome: np.ndarray, sigma: float, children: list[Artefact], provenance: dict | None = None, hidden: int = 10
) -> Artefact:
    return from_dict(
        {
            "format": FORMAT,
            "sensors": SENSORS,
            "kind": Experiment.COMPOSITE,
            "task": Stage.ALLOCATION,
            "inputs": list(allocation_inputs(len(children))),
            "hidden": hidden,
            "outputs": len(children),
            "genome": [float(g) for g in genome],
            "sigma": float(sigma),
            "children": [c.to_dict() for c in children],
            "provenance": provenance or {},
        }
    )


def _reject_constant(name: str) -> None:
    raise ArtefactError("genome", f"{name} is not allowed in an artefact")


def loads(text: str) -> Artefact:
    if len(text) > MAX_BYTES:
        raise ArtefactError("document", f"has {len(text)} characters, more than an artefact may ({MAX_BYTES})")
    try:
        doc = json.loads(text, parse_constant=_reject_constant)
    except ArtefactError:
        raise
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ArtefactError("document", f"not valid JSON ({exc})") from None
    except RecursionError:
        raise ArtefactError("document", "is nested too deeply to be an artefact") from None
    except ValueError as exc:  # e.g. an integer of more digits than Python converts
        raise ArtefactError("document", f"not valid JSON ({exc})") from None
    return from_dict(doc)


def load(path: str | Path) -> Artefact:
    p = Path(path)
    try:
        if not p.is_file():  # a FIFO would block, /dev/zero never ends, a directory is not a file
            raise ArtefactError(
                "file", f"{p} is not a regular file" if p.exists() else f"cannot read {p}: No such file or directory"
            )
        with p.open("rb") as f:
            raw = f.read(MAX_BYTES + 1)
    except OSError as exc:
        raise ArtefactError("file", f"cannot read {p}: {exc.strerror}") from None
    if len(raw) > MAX_BYTES:
        raise ArtefactError("file", f"{p} is larger than an artefact may be ({MAX_BYTES} bytes)")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ArtefactError("document", f"{p} is not UTF-8") from None
    return loads(text)


def save(artefact: Artefact, path: str | Path) -> None:
    Path(path).write_text(artefact.to_json(), encoding="utf-8")


def from_dict(doc: Any, where: str = "", depth: int = 0) -> Artefact:
    def err(name: str, message: str) -> ArtefactError:
        return ArtefactError(f"{where}{name}", message)

    if not isinstance(doc, dict):
        raise err("document", f"must be a JSON object, got {type(doc).__name__}")
    for name in ("format", "kind", "task"):
        if name in doc and not isinstance(doc[name], str):
            raise err(name, f"must be a string, got {type(doc[name]).__name__}")
    if doc.get("format") != FORMAT:
        raise err("format", f"must be {FORMAT!r}, got {doc.get('format')!r}")
    if "sensors" not in doc:
        raise SensorVersionError(
            f"{where}sensors",
            "this controller was evolved under SPEC v1 sensors (the held "
            "resource not counted, counts as min(n, 10)/10); under v2 it would read other "
            "inputs than it was evolved on, so its behaviour and stored metrics do not carry "
            "over. Evolve it again with this version",
        )
    if doc["sensors"] != SENSORS:
        raise err("sensors", f"must be {SENSORS} (the SPEC version of the observation), got {doc['sensors']!r}")
    kind = doc.get("kind")
    if kind not in KINDS:
        raise err("kind", f"must be one of {KINDS}, got {kind!r}")
    task = doc.get("task")
    if task not in TASKS:
        raise err("task", f"must be one of {tuple(TASKS)}, got {task!r}")
    if (kind == Experiment.COMPOSITE) != (task == Stage.ALLOCATION):
        raise err("task", f"a {kind} artefact cannot have task {task!r}")

    outputs = doc.get("outputs")
    if isinstance(outputs, bool) or not isinstance(outputs, int) or outputs < 1:
        raise err("outputs", f"must be a positive integer, got {outputs!r}")
    hidden = doc.get("hidden")
    if isinstance(hidden, bool) or not isinstance(hidden, int) or not 1 <= hidden <= 1024:
        raise err("hidden", f"must be an integer in 1..1024, got {hidden!r}")

    children: tuple[Artefact, ...] = ()
    if kind == Experiment.COMPOSITE:
        if depth >= MAX_DEPTH:
            raise err("children", f"the tree is deeper than {MAX_DEPTH} levels")
        raw_children = doc.get("children")
        if not isinstance(raw_children, list) or len(raw_children) < 2:
            raise err("children", "a composite needs a list of at least two children")
        if outputs != len(raw_children):
            raise err(
                "outputs",
                f"an arbitrator over {len(raw_children)} children has {len(raw_children)} outputs, not {outputs}",
            )
        children = tuple(from_dict(c, f"{where}children[{i}].", depth + 1) for i, c in enumerate(raw_children))
        for i, child in enumerate(children):
            if child.kind == "elman" and child.task not in PRIMITIVES:
                raise err(f"children[{i}].task", f"a leaf must be one of {PRIMITIVES}, got {child.task!r}")
        expected_inputs = allocation_inputs(outputs)
    else:
        if "children" in doc:
            raise err("children", "only a composite artefact has children")
        spec = TASKS[task]
        if outputs != spec.outputs:
            raise err("outputs", f"a {task} network has {spec.outputs} outputs, not {outputs}")
        expected_inputs = None  # a network reads any observations by name (SPEC §3's are its task's default)

    inputs = doc.get("inputs")
    if expected_inputs is not None:
        if not isinstance(inputs, list) or tuple(inputs) != tuple(expected_inputs):
            raise err("inputs", f"must be {list(expected_inputs)} for task {task!r}, got {inputs!r}")
    else:
        if not isinstance(inputs, list) or not inputs:
            raise err("inputs", f"must be a non-empty list of observation names, got {inputs!r}")
        for i, name in enumerate(inputs):
            if name not in OBSERVATION_NAMES:
                raise err(
                    "inputs", f"input {i} is {name!r}, not one of the observation's names {list(OBSERVATION_NAMES)}"
                )
            if inputs.index(name) != i:
                raise err("inputs", f"{name!r} is read twice")

    genome = doc.get("genome")
    shape = ElmanShape(len(inputs), hidden, outputs)
    if not isinstance(genome, list):
        raise err("genome", "must be a list of numbers")
    if len(genome) != shape.n_genes:
        raise err("genome", f"has {len(genome)} genes; a {len(inputs)}-{hidden}-{outputs} network has {shape.n_genes}")
    if not all(isinstance(g, (int, float)) and not isinstance(g, bool) for g in genome):
        raise err("genome", "must contain numbers only")
    try:
        values = np.array(genome, dtype=np.float64)
    except OverflowError:
        raise err("genome", "contains an integer too large for a weight") from None
    if not np.all(np.isfinite(values)):
        raise err("genome", "contains NaN or infinite values")
    if np.any(np.abs(values) > 1.0):
        raise err("genome", f"weights must lie in [-1, 1]; found {values[np.argmax(np.abs(values))]!r}")
    values.setflags(write=False)

    sigma = doc.get("sigma")
    if (
        isinstance(sigma, bool)
        or not isinstance(sigma, (int, float))
        or abs(sigma) > 1e300
        or not math.isfinite(sigma)
        or sigma <= 0
    ):
        raise err("sigma", f"must be a positive finite number, got {sigma!r}")
    provenance = doc.get("provenance", {})
    if not isinstance(provenance, dict):
        raise err("provenance", "must be a JSON object")
    return Artefact(kind, task, tuple(inputs), hidden, outputs, values, float(sigma), children, provenance)


def world_fields(config) -> dict:
    """The fields of a WorldConfig that differ from the defaults, as JSON (tuples as lists): what a champion's
    provenance records of the world it was evolved in ({} for the paper's)."""
    default = WorldConfig()
    out = {}
    for f in fields(WorldConfig):
        value = getattr(config, f.name)
        if value != getattr(default, f.name):
            out[f.name] = list(value) if isinstance(value, tuple) else value
    return out


def evolved_world(artefact: Artefact):
    """The world an artefact was evolved in (its provenance's ``world``), for playing it back where it
    learned; the paper's world for an artefact that does not say."""
    values = artefact.provenance.get("world") or {}
    if not isinstance(values, dict):
        raise ArtefactError("provenance.world", "must be a JSON object of WorldConfig fields")
    try:
        return replace_config(WorldConfig(), **{k: tuple(v) if isinstance(v, list) else v for k, v in values.items()})
    except ConfigError as exc:
        raise ArtefactError(f"provenance.world.{exc.field}", exc.message) from None
    except TypeError as exc:
        raise ArtefactError("provenance.world", str(exc)) from None
