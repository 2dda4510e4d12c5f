"""Reading an experiment document (YAML or JSON): every problem is one ConfigError whose field is the path
of the bad element, e.g. ``tree.children[1].fitness: unknown term 'F_xy'; known: F_ex, F_de, F_tr, F1, F2``."""

from __future__ import annotations

import math
import re
from dataclasses import fields
from pathlib import Path

import yaml

from services.es.strategy import STRATEGY_NAMES
from services.run.documents.model import (
    ARBITRATOR,
    DRIVES,
    FORMAT,
    GRIPS,
    LEAF,
    Document,
    Evolution,
    Fitness,
    Network,
    Node,
    Training,
)
from services.run.presets import OVERRIDES, PRESETS
from worker.controllers.tasks import PRIMITIVES
from worker.errors import ConfigError, PlacementError, clipped, shown
from worker.fitness import ACCOUNTING, FITNESS, weighted_sum
from worker.names import Experiment, PresetName
from worker.seeding import generator
from worker.sim.config import WorldConfig
from worker.sim.layout import sample_layout
from worker.sim.observation import OBSERVATION_NAMES

MAX_BYTES = 256 * 1024
MAX_NODES = 64
MAX_DEPTH = 8
NAME = re.compile(r"[a-z][a-z0-9_-]{0,31}")
COUNTS = ("n_resources", "n_packages", "n_robots")
"""What an arbitrator reads (SPEC §3), besides its own previous outputs."""
MAX_HIDDEN = 256
DOCUMENT_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._+=-]{0,63}")
WORLD_INT_MAX = {
    "n_robots": 1000,
    "n_resources": 2000,
    "n_packages": 500,
    "resources_per_package": 50,
    "placement_attempts": 100_000,
    "coverage_samples": 10_000,
    "solver_iterations": 100,
    "failures": 1000,
}
WORLD_FLOAT_MAX = {"arena_width": 1000.0, "arena_height": 1000.0, "wall_thickness": 100.0}
MAX_BOLLARDS = 10_000
"""Bounds on a document's counts and sizes, so that reading one (it places its objects once) stays quick; 300 robots is
the largest swarm measured (docs/speed.md)."""
WORLD_FIELDS = {f.name: f for f in fields(WorldConfig)}
TOP = ("format", "name", "description", "seed", "preset", "world", "tree")
NODE = ("name", "kind", "task", "network", "fitness", "evolution", "training", "gripper", "children")
LEAF_TASKS = tuple(PRIMITIVES)
SINGLE_TASKS = (Experiment.SINGLE_A, Experiment.SINGLE_B)
GRIPPER = dict(zip(("never", "always", "output"), GRIPS))


class _NoAliases(yaml.SafeLoader):
    """YAML without anchors and aliases: a few aliases can expand to gigabytes (a "billion laughs")."""

    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent):
            event = self.peek_event()
            raise ConfigError(
                "document", f"line {event.start_mark.line + 1}: YAML aliases are not allowed in an experiment document"
            )
        return super().compose_node(parent, index)


def load_source(path: str | Path) -> dict:
    """A document file's content as data (checked by ``from_dict``; kept verbatim with the run)."""
    p = Path(path)
    try:
        if not p.is_file():
            raise ConfigError("document", f"{p} is not a file" if p.exists() else f"{p}: No such file")
        with p.open("rb") as f:
            raw = f.read(MAX_BYTES + 1)
    except OSError as exc:
        raise ConfigError("document", f"cannot read {p}: {exc.strerror}") from None
    return source_of(raw, str(p))


def load_text(raw: bytes | str, source: str = "document") -> Document:
    return from_dict(source_of(raw, source))


def source_of(raw: bytes | str, source: str = "document"):
    """A document's YAML or JSON text as data (JSON is YAML)."""
    if len(raw) > MAX_BYTES:
        raise ConfigError("document", f"{source} is larger than an experiment document may be ({MAX_BYTES} bytes)")
    try:
        text = raw.decode("utf-8") if isinstance(raw, bytes) else raw
        data = yaml.load(text, Loader=_NoAliases)  # noqa: S506 - a SafeLoader without aliases
    except UnicodeDecodeError:
        raise ConfigError("document", f"{source} is not UTF-8") from None
    except RecursionError:
        raise ConfigError("document", f"{source} is nested too deeply to be an experiment document") from None
    except ValueError as exc:  # e.g. an integer of more digits than Python converts
        raise ConfigError("document", f"{source} holds a value that cannot be read: {str(exc)[:200]}") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise ConfigError(
            "document", f"{source} is not valid YAML or JSON{where}: {getattr(exc, 'problem', None) or exc}"
        ) from None
    return data


def from_dict(data) -> Document:
    _object(data, "document", TOP, required=("format", "tree"))
    if data["format"] != FORMAT:
        raise ConfigError("format", f"must be {FORMAT!r}, got {shown(data['format'])}")
    name = data.get("name", "experiment")
    if not isinstance(name, str) or not DOCUMENT_NAME.fullmatch(name):
        raise ConfigError(
            "name",
            "must be 1 to 64 letters, digits, '.', '_', '+', '=' or '-', starting with a "
            f"letter or digit (it names the runs and, in a comparison, files), got {shown(name)}",
        )
    description = data.get("description", "")
    if not isinstance(description, str) or len(description) > 10_000:
        raise ConfigError("description", "must be a text of at most 10000 characters")
    seed = data.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**63:
        raise ConfigError("seed", f"must be a non-negative integer below 2**63, got {shown(seed)}")
    preset = data.get("preset", PresetName.SMALL)
    if not isinstance(preset, str) or preset not in PRESETS:
        raise ConfigError("preset", f"must be one of {tuple(PRESETS)}, got {shown(preset)}")
    world = world_of(_given(data, "world"))
    tree = _node(data["tree"], "tree", 0)
    nodes = list(tree.walk())
    if len(nodes) > MAX_NODES:
        raise ConfigError("tree", f"has {len(nodes)} nodes, more than a document may ({MAX_NODES})")
    _check_names(data["tree"], "tree", {})
    _check_training(tree)
    return Document(name, seed, preset, world, tree, description)


# --- the world ---------------------------------------------------------------------------------------


def world_of(data) -> dict:
    """The world's fields as given, checked: each a WorldConfig field of the right type, the whole a world
    whose objects can be placed."""
    _object(data, "world", tuple(WORLD_FIELDS))
    values = {}
    for key, value in data.items():
        default = getattr(WorldConfig(), key)
        where = f"world.{key}"
        if isinstance(default, tuple):
            if not isinstance(value, list) or len(value) != len(default) or not all(_is_number(v) for v in value):
                raise ConfigError(where, f"must be a list of {len(default)} numbers, got {shown(value)}")
            values[key] = [float(v) for v in value]
        elif isinstance(default, bool):
            if not isinstance(value, bool):
                raise ConfigError(where, f"must be true or false, got {shown(value)}")
            values[key] = value
        elif isinstance(default, int):
            hi = WORLD_INT_MAX.get(key, 1_000_000)
            if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= hi:
                raise ConfigError(where, f"must be an integer in 0..{hi}, got {shown(value)}")
            values[key] = value
        else:
            hi = WORLD_FLOAT_MAX.get(key, 1e6)
            if not _is_number(value) or abs(value) > hi:
                raise ConfigError(where, f"must be a number of at most {hi:g} in size, got {shown(value)}")
            values[key] = float(value)
    config = world_config(values)
    if len(config.bollard_ys) > MAX_BOLLARDS:
        raise ConfigError(
            "world.bollard_spacing",
            f"makes {len(config.bollard_ys)} bollards along the nest, more than a world may have ({MAX_BOLLARDS})",
        )
    try:
        sample_layout(config, generator(0))
    except PlacementError as exc:
        raise ConfigError(f"world.{exc.field}", f"the objects cannot be placed: {exc.message}") from None
    return values


def world_config(values: dict) -> WorldConfig:
    try:
        return WorldConfig(**{k: tuple(v) if isinstance(v, list) else v for k, v in values.items()})
    except ConfigError as exc:
        raise ConfigError(f"world.{exc.field}", exc.message) from None


# --- the tree ----------------------------------------------------------------------------------------


def _node(data, where: str, depth: int) -> Node:
    if depth >= MAX_DEPTH:
        raise ConfigError(where, f"is deeper than a tree may be ({MAX_DEPTH} levels)")
    _object(data, where, NODE, required=("name", "kind", "fitness"))
    name = data["name"]
    if not isinstance(name, str) or not NAME.fullmatch(name):
        raise ConfigError(
            f"{where}.name", f"must be a lower-case name (letters, digits, '-', '_'; at most 32), got {shown(name)}"
        )
    kind = data["kind"]
    if kind not in (LEAF, ARBITRATOR):
        raise ConfigError(f"{where}.kind", f"must be {LEAF!r} or {ARBITRATOR!r}, got {shown(kind)}")
    fitness = _fitness(data["fitness"], f"{where}.fitness")
    evolution = _evolution(_given(data, "evolution"), f"{where}.evolution")
    if kind == LEAF:
        if "children" in data:
            raise ConfigError(f"{where}.children", "a leaf has no children; make it an arbitrator")
        tasks = SINGLE_TASKS if depth == 0 else LEAF_TASKS  # a tree of one leaf is a single network
        task = data.get("task", name if name in tasks else None)
        if not isinstance(task, str) or task not in tasks:
            raise ConfigError(
                f"{where}.task",
                f"must be one of {tasks} (what the leaf does: its gripper, outputs and subtask), got {shown(task)}"
                if "task" in data
                else f"is missing: a leaf not named after its task says which of {tasks} it is",
            )
        gripper = data.get("gripper", "never")
        if not isinstance(gripper, str) or gripper not in GRIPPER:
            raise ConfigError(f"{where}.gripper", f"must be one of {tuple(GRIPPER)}, got {shown(gripper)}")
        network = _leaf_network(data.get("network"), f"{where}.network", GRIPPER[gripper])
        training = _training(_given(data, "training"), f"{where}.training")
        return Node(name, kind, network, fitness, evolution, training, GRIPPER[gripper], task=str(task))
    for key in ("gripper", "task"):
        if key in data:
            raise ConfigError(f"{where}.{key}", "belongs to a leaf: an arbitrator only picks among its children")
    children = data.get("children")
    if not isinstance(children, list) or len(children) < 2:
        raise ConfigError(
            f"{where}.children", f"an arbitrator needs a list of at least 2 children, got {shown(children)}"
        )
    nodes = tuple(_node(c, f"{where}.children[{i}]", depth + 1) for i, c in enumerate(children))
    network = _arbitrator_network(_given(data, "network"), f"{where}.network", len(nodes))
    training = _training(_given(data, "training"), f"{where}.training")
    return Node(name, kind, network, fitness, evolution, training, children=nodes)


def _leaf_network(data, where: str, grip: str) -> Network:
    _object(data, where, ("inputs", "hidden", "outputs"), required=("inputs", "hidden"))
    inputs = data["inputs"]
    if not isinstance(inputs, list) or not inputs:
        raise ConfigError(f"{where}.inputs", f"must be a non-empty list of input names, got {shown(inputs)}")
    for i, name in enumerate(inputs):
        if name not in OBSERVATION_NAMES:
            raise ConfigError(
                f"{where}.inputs[{i}]", f"unknown input {shown(name)}; known: " + ", ".join(OBSERVATION_NAMES)
            )
        if inputs.index(name) != i:
            raise ConfigError(f"{where}.inputs[{i}]", f"{name!r} is already input {inputs.index(name)}")
    hidden = _int(data["hidden"], f"{where}.hidden", 1, MAX_HIDDEN)
    wanted = 3 if grip == "output" else 2
    outputs = _int(data.get("outputs", wanted), f"{where}.outputs", 1, 3)
    if outputs != wanted:
        raise ConfigError(
            f"{where}.outputs",
            f"a leaf whose gripper is {_gripper_name(grip)!r} has {wanted} outputs "
            f"(two wheels{', and the gripper' if wanted == 3 else ''}), got {outputs}",
        )
    return Network(tuple(inputs), hidden, outputs)


def _gripper_name(grip: str) -> str:
    return next(k for k, v in GRIPPER.items() if v == grip)


def _arbitrator_network(data, where: str, children: int) -> Network:
    _object(data, where, ("inputs", "hidden", "outputs"))
    expected = list(COUNTS) + [f"prev_out{k}" for k in range(children)]
    inputs = data.get("inputs", expected)
    if inputs != expected:
        raise ConfigError(
            f"{where}.inputs",
            f"an arbitrator over {children} children reads {expected} "
            f"(the counts and its own previous outputs), got {shown(inputs)}",
        )
    hidden = _int(data.get("hidden", 10), f"{where}.hidden", 1, MAX_HIDDEN)
    outputs = _int(data.get("outputs", children), f"{where}.outputs", 1, MAX_NODES)
    if outputs != children:
        raise ConfigError(f"{where}.outputs", f"an arbitrator has one output per child ({children}), got {outputs}")
    return Network(tuple(inputs), hidden, outputs)


def _fitness(data, where: str) -> Fitness:
    short = isinstance(data, str)  # `fitness: F2`, the short form of {term: F2}
    if short:
        data = {"term": data}
    if isinstance(data, dict) and "sum" in data:
        _object(data, where, ("sum",))
        weights = data["sum"]
        _object(weights, f"{where}.sum", ACCOUNTING)
        if not weights:
            raise ConfigError(f"{where}.sum", f"needs at least one term; known: {', '.join(ACCOUNTING)}")
        for term, w in weights.items():
            if not _is_number(w):
                raise ConfigError(f"{where}.sum.{term}", f"must be a finite number, got {shown(w)}")
        return Fitness(weighted_sum({t: float(w) for t, w in weights.items()}))
    _object(data, where, ("term", "collision_weight"), required=("term",))
    term = data["term"]
    if not isinstance(term, str) or term not in FITNESS:
        raise ConfigError(
            where if short else f"{where}.term",
            f"unknown term {shown(term)}; known: {', '.join(FITNESS)} (or a weighted sum, "
            f"{{sum: {{term: weight, …}}}})",
        )
    w = data.get("collision_weight")
    if w is not None:
        if term != "F_ex":
            raise ConfigError(f"{where}.collision_weight", f"applies to F_ex only, not to {term}")
        lo, hi = OVERRIDES["collision_weight"]
        if not _is_number(w) or not lo <= w <= hi:
            raise ConfigError(f"{where}.collision_weight", f"must be a number in {lo}..{hi}, got {shown(w)}")
        w = float(w)
    return Fitness(term, w)


EVOLUTION_BOUNDS = {
    "mu": OVERRIDES["mu"],
    "lam": OVERRIDES["lam"],
    "generations": OVERRIDES["generations"],
    "episodes": OVERRIDES["episodes"],
    "heldout": OVERRIDES["heldout"],
    "steps": OVERRIDES["steps_full"],
}


def _evolution(data, where: str) -> Evolution:
    _object(data, where, tuple(f.name for f in fields(Evolution)))
    values = {k: _int(data[k], f"{where}.{k}", *EVOLUTION_BOUNDS[k]) for k in EVOLUTION_BOUNDS if k in data}
    if "strategy" in data and data["strategy"] not in STRATEGY_NAMES:
        raise ConfigError(f"{where}.strategy", f"must be one of {STRATEGY_NAMES}, got {shown(data['strategy'])}")
    if "common_layouts" in data and not isinstance(data["common_layouts"], bool):
        raise ConfigError(f"{where}.common_layouts", f"must be true or false, got {shown(data['common_layouts'])}")
    return Evolution(**values, strategy=data.get("strategy"), common_layouts=data.get("common_layouts"))


def _training(data, where: str) -> Training:
    _object(data, where, ("drives", "otherwise"))
    drives = data.get("drives", "always")
    if drives not in DRIVES:
        raise ConfigError(f"{where}.drives", f"must be one of {DRIVES}, got {shown(drives)}")
    otherwise = data.get("otherwise")
    if drives == "always" and otherwise is not None:
        raise ConfigError(f"{where}.otherwise", "a candidate that drives always leaves nothing to another leaf")
    if drives != "always" and otherwise is None:
        raise ConfigError(f"{where}.otherwise", f"names the leaf whose champion drives where {drives!r} does not hold")
    if otherwise is not None and not isinstance(otherwise, str):
        raise ConfigError(f"{where}.otherwise", f"must name a leaf, got {shown(otherwise)}")
    return Training(drives, otherwise)


def _check_names(data, where: str, seen: dict[str, str]) -> None:
    """Every node's name is its own: a stage, a champion and a training partner are found by it."""
    name = data["name"]
    if name in seen:
        raise ConfigError(f"{where}.name", f"{name!r} is already the name of {seen[name]}")
    seen[name] = where
    for i, child in enumerate(data.get("children") or []):
        _check_names(child, f"{where}.children[{i}]", seen)


def _check_training(tree: Node) -> None:
    """The root drives always; each ``otherwise`` names another node; and no node needs, through its
    children and its ``otherwise``, a champion that needs it."""
    paths = node_paths(tree, "tree")
    nodes = {n.name: n for n in tree.walk()}
    if tree.training.otherwise is not None:
        raise ConfigError("tree.training", "the root drives always: there is nothing above it to drive otherwise")
    for node in nodes.values():
        other = node.training.otherwise
        if other is not None and (other not in nodes or other == node.name):
            raise ConfigError(
                f"{paths[node.name]}.training.otherwise",
                f"{shown(other)} is not another node of this tree; its nodes: {sorted(nodes)}",
            )

    def needs(n: Node) -> list[str]:
        return [c.name for c in n.children] + ([n.training.otherwise] if n.training.otherwise else [])

    state: dict[str, int] = {}  # 1: being visited, 2: done

    def visit(name: str, chain: list[str]) -> None:
        if state.get(name) == 2:
            return
        if state.get(name) == 1:
            start = chain.index(name)
            first = chain[start]
            raise ConfigError(
                f"{paths[first]}.training.otherwise",
                "a cycle: " + " → ".join([*chain[start:], name]) + "; every node's champions must be evolved before it",
            )
        state[name] = 1
        for dep in needs(nodes[name]):
            visit(dep, [*chain, name])
        state[name] = 2

    for name in nodes:
        visit(name, [])


def node_paths(node: Node, where: str) -> dict[str, str]:
    """Each node's path in the document (tree.children[1]...), by its name."""
    out = {node.name: where}
    for i, child in enumerate(node.children):
        out.update(node_paths(child, f"{where}.children[{i}]"))
    return out


# --- small checks ------------------------------------------------------------------------------------


def _object(data, where: str, known: tuple[str, ...], required: tuple[str, ...] = ()) -> None:
    if not isinstance(data, dict):
        raise ConfigError(where, f"must be a mapping, got {type(data).__name__}")
    for key in data:
        if key not in known:
            raise ConfigError(
                f"{where}.{clipped(str(key))}" if where != "document" else clipped(str(key)),
                f"unknown field; known: {', '.join(known)}",
            )
    for key in required:
        if key not in data:
            raise ConfigError(f"{where}.{key}" if where != "document" else key, "is missing")


def _given(data: dict, key: str):
    """An optional mapping: {} when left out or left empty (``world:`` in YAML); anything else is checked."""
    value = data.get(key)
    return {} if value is None else value


def _int(value, where: str, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise ConfigError(where, f"must be an integer in {lo}..{hi}, got {shown(value)}")
    return value


def _is_number(value) -> bool:
    try:
        return not isinstance(value, bool) and isinstance(value, (int, float)) and math.isfinite(value)
    except OverflowError:  # an integer of more digits than a float holds
        return False
