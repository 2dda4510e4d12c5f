"""An experiment document, with the run's preset, overrides and seed, as the stages the pipeline evolves.

Each node's budget is the preset's for its role (a single network; a leaf under an arbitrator; an
arbitrator), then the node's own ``evolution``, then the run's ``--set`` overrides as for a built-in arm
(``mu``, ``lam``, … for every node, ``allocation_*`` for arbitrators, ``steps_subtask`` for leaves under an
arbitrator, ``steps_full`` for the rest). A paper arm's document gives exactly the stage plans of the
built-in arm (tests/services/run/test_documents.py), so the same seed evolves the same bits.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, replace

from services.run.documents.model import ARBITRATOR, FORMAT, LEAF, Document, Node
from services.run.documents.parse import MAX_BYTES, from_dict, node_paths, world_config
from services.run.experiment import StagePlan
from services.run.presets import ALLOCATION_PREFIX, PRESETS, check_sigma0, resolve
from worker.controllers.tasks import TASKS
from worker.errors import ConfigError, shown
from worker.names import Experiment, PresetName, Stage
from worker.protocols import NEEDS, TrainedNode
from worker.sim.config import WorldConfig

BUDGET_KEYS = ("mu", "lam", "generations", "episodes", "heldout")
# The trees today's worker runs (worker/protocols.py): the paper's composite and its two single networks.
PAPER_LEAVES = {
    Stage.EXPLORATION: ("never", "always", None),
    Stage.DECOMPOSITION: ("never", "package_in_view", Stage.EXPLORATION),
    Stage.TRANSPORTATION: ("always", "resource_at_hand", Stage.EXPLORATION),
}
"""Leaf → (gripper, when its candidate drives, which champion drives otherwise), as SPEC §4 trains them."""
PAPER_SINGLES = {Experiment.SINGLE_A: "always", Experiment.SINGLE_B: "output"}


@dataclass(frozen=True)
class DocumentSpec:
    """A run of a document: what ``ExperimentSpec`` is for a built-in arm (the pipeline reads either)."""

    document: Document
    source: dict
    """The document as submitted (stored verbatim with the run)."""
    preset: str
    seed: int
    overrides: tuple[tuple[str, object], ...] = ()

    def __post_init__(self) -> None:
        resolve(self.preset, dict(self.overrides))  # names a bad override
        if "f2_bootstrap" in dict(self.overrides):
            raise ConfigError(
                "overrides.f2_bootstrap",
                "a document names each node's fitness itself: write F2 "
                "with other weights as a sum (sum_d_ir, coverage, sum_d_rp)",
            )
        trainable(self.document.tree)
        self.stages()  # validates each node's resolved budget

    @staticmethod
    def make(
        source: dict, preset: str | None = None, seed: int | None = None, overrides: dict | None = None
    ) -> DocumentSpec:
        doc = from_dict(source)
        try:
            size = len(json.dumps(source))
        except (TypeError, ValueError) as exc:  # a YAML date as a key, an integer too long to print
            raise ConfigError("document", f"holds a value JSON cannot carry: {str(exc)[:200]}") from None
        if size > MAX_BYTES:
            raise ConfigError("document", f"is larger than an experiment document may be ({MAX_BYTES} bytes)")
        return DocumentSpec(
            doc,
            source,
            preset or doc.preset,
            doc.seed if seed is None else seed,
            tuple(sorted((overrides or {}).items())),
        )

    @property
    def experiment(self) -> str:
        return Experiment.COMPOSITE if self.document.tree.kind == ARBITRATOR else self.document.tree.name

    @property
    def fitness(self) -> str:
        return self.document.tree.fitness.term

    @property
    def top_fitness(self) -> str:
        return self.fitness

    @property
    def world(self) -> WorldConfig:
        return world_config(self.document.world)

    @property
    def sha256(self) -> str:
        return document_sha256(self.source)

    def stages(self) -> list[StagePlan]:
        """The nodes in the order they are evolved (children first), each as a stage plan."""
        tree = self.document.tree
        paper = is_paper_tree(tree)
        nodes = {n.name: n for n in tree.walk()}

        def as_paper(node: Node) -> bool:
            """A paper leaf beside a paper partner is trained by its name's protocol in any tree: the same
            bits as data would give, and the same stage (and stage-cache key) as in the paper's own tree."""
            other = node.training.otherwise
            return is_paper_leaf(node) and (other is None or as_paper(nodes[other]))

        return [self._plan(node, tree, None if paper or as_paper(node) else trained_node(node)) for node in tree.walk()]

    def _plan(self, node: Node, tree: Node, trained: TrainedNode | None) -> StagePlan:
        p, over = PRESETS[self.preset], dict(self.overrides)
        role = "single" if node is tree and node.kind == LEAF else node.kind
        base, steps = {
            "single": (p.single, p.steps_full),
            LEAF: (p.composite, p.steps_subtask),
            ARBITRATOR: (p.allocation, p.steps_full),
        }[role]
        e = node.evolution
        budget = replace(base, **{k: getattr(e, k) for k in BUDGET_KEYS if getattr(e, k) is not None})
        budget = replace(budget, **{k: over[k] for k in BUDGET_KEYS if k in over})
        if role == ARBITRATOR:
            budget = replace(
                budget, **{k: over[f"{ALLOCATION_PREFIX}{k}"] for k in BUDGET_KEYS if f"{ALLOCATION_PREFIX}{k}" in over}
            )
        steps = e.steps or steps
        steps = over.get("steps_subtask" if role == LEAF else "steps_full", steps)
        if budget.lam < budget.mu:
            raise ConfigError(
                f"{self._path(node)}.evolution.lam",
                f"lam ({budget.lam}) must be at least mu "
                f"({budget.mu}) for this node, with preset {self.preset!r} and the overrides",
            )
        weight = None
        if node.fitness.term == "F_ex":
            weight = node.fitness.collision_weight
            weight = float(over["collision_weight"]) if "collision_weight" in over else weight
            weight = weight if weight is not None else p.collision_weight
        strategy = over.get("strategy", e.strategy or p.strategy)
        common = over.get("common_layouts", p.common_layouts if e.common_layouts is None else e.common_layouts)
        needs = tuple(c.name for c in node.children) + ((node.training.otherwise,) if node.training.otherwise else ())
        sigma0 = float(over["sigma0"]) if "sigma0" in over else None
        check_sigma0(sigma0, strategy)  # this node's own strategy
        return StagePlan(
            node.name, node.fitness.term, budget, steps, needs, common, weight, strategy, trained, sigma0=sigma0
        )

    def _path(self, node: Node) -> str:
        return node_paths(self.document.tree, "tree")[node.name]  # names are unique within a tree

    def world_steps(self) -> int:
        return sum(plan.world_steps() for plan in self.stages())

    def as_dict(self) -> dict:
        """The run's spec as stored, with the document verbatim."""
        return {**self.provenance(), "document": self.source}

    def provenance(self) -> dict:
        """What a champion records of its run: the document by name and SHA-256, not in full (a composite
        holds its children's provenance too)."""
        return {
            "experiment": self.experiment,
            "fitness": self.fitness,
            "preset": self.preset,
            "seed": self.seed,
            "overrides": dict(self.overrides),
            "document_name": self.document.name,
            "document_sha256": self.sha256,
        }


def document_sha256(source: dict) -> str:
    return hashlib.sha256(json.dumps(source, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


def is_paper_tree(tree: Node) -> bool:
    """The paper's composite or one of its single networks, exactly: their stages run by their names'
    protocols (worker/protocols.py), as the built-in arms do."""
    try:
        paper_tree(tree)
    except ConfigError:
        return False
    return True


def paper_tree(tree: Node) -> None:
    """Refuse, naming the node, what is not the paper's composite (an arbitrator over exploration,
    decomposition, transportation with SPEC §4's training) or one of its single networks."""
    if tree.kind == LEAF:
        if tree.name not in PAPER_SINGLES:
            _unsupported("tree.name", f"a single network is {' or '.join(PAPER_SINGLES)}, got {tree.name!r}")
        _paper_network(tree, "tree")
        if tree.grip != {"always": "on", "output": "output"}[PAPER_SINGLES[tree.name]]:
            _unsupported("tree.gripper", f"{tree.name}'s gripper is {PAPER_SINGLES[tree.name]!r}")
        return
    names = [c.name for c in tree.children]
    if tree.name != Stage.ALLOCATION or names != list(NEEDS[Stage.ALLOCATION]):
        _unsupported(
            "tree",
            f"an arbitrator named {Stage.ALLOCATION!r} over the leaves "
            f"{list(NEEDS[Stage.ALLOCATION])}, got {tree.name!r} over {names}",
        )
    _paper_network(tree, "tree")
    for i, leaf in enumerate(tree.children):
        where = f"tree.children[{i}]"
        if leaf.kind != LEAF or leaf.task != leaf.name:
            _unsupported(where, f"{leaf.name} as a leaf of task {leaf.name}")
        _paper_network(leaf, where)
        grip, drives, otherwise = PAPER_LEAVES[leaf.name]
        if leaf.grip != {"never": "off", "always": "on"}[grip]:
            _unsupported(f"{where}.gripper", f"{leaf.name}'s gripper is {grip!r}")
        if (leaf.training.drives, leaf.training.otherwise) != (drives, otherwise):
            _unsupported(
                f"{where}.training",
                f"{leaf.name} trained as SPEC §4 says: drives {drives!r}"
                + (f", otherwise {otherwise!r}" if otherwise else ""),
            )


def is_paper_leaf(node: Node) -> bool:
    """One of the paper's leaves exactly: its name, SPEC §3 network, gripper and SPEC §4 training."""
    if node.kind != LEAF or node.name not in PAPER_LEAVES:
        return False
    task, (grip, drives, otherwise) = TASKS[node.name], PAPER_LEAVES[node.name]
    return (
        node.task == node.name
        and (node.network.inputs, node.network.hidden, node.network.outputs) == (task.inputs, task.hidden, task.outputs)
        and node.grip == {"never": "off", "always": "on"}[grip]
        and (node.training.drives, node.training.otherwise) == (drives, otherwise)
    )


def trainable(tree: Node) -> None:
    """Refuse, naming the node, a tree today's worker cannot train: any tree of arbitrators (any names,
    depths, hidden sizes and training rules) over leaves that each do one of the paper's subtasks (its task:
    the task's outputs and gripper; the leaf's own name, inputs by name and hidden size); a single network
    is the paper's SingleA or SingleB."""
    if tree.kind == LEAF or is_paper_tree(tree):
        paper_tree(tree)
        return
    paths = node_paths(tree, "tree")
    for node in tree.walk():
        if node.kind != LEAF:
            continue
        where = paths[node.name]
        task = TASKS[node.task]
        if node.network.outputs != task.outputs:
            _unsupported(f"{where}.network.outputs", f"a {node.task} leaf's {task.outputs} outputs")
        grip = PAPER_LEAVES[node.task][0]
        if node.grip != {"never": "off", "always": "on"}[grip]:
            _unsupported(f"{where}.gripper", f"a {node.task} leaf's gripper, {grip!r}")


def trained_node(node: Node) -> TrainedNode:
    if node.kind == LEAF:
        return TrainedNode(
            LEAF, node.task, node.network.hidden, (), node.training.drives, node.training.otherwise, node.network.inputs
        )
    return TrainedNode(
        ARBITRATOR,
        str(Stage.ALLOCATION),
        node.network.hidden,
        tuple(c.name for c in node.children),
        node.training.drives,
        node.training.otherwise,
    )


def _paper_network(node: Node, where: str) -> None:
    task = TASKS[node.name]
    want = (task.inputs if node.kind == LEAF else node.network.inputs, task.hidden, task.outputs)
    got = (node.network.inputs, node.network.hidden, node.network.outputs)
    if got != want:
        _unsupported(
            f"{where}.network",
            f"{node.name}'s SPEC §3 network: inputs {list(want[0])}, hidden "
            f"{want[1]}, outputs {want[2]}; got inputs {list(got[0])}, hidden {got[1]}, outputs {got[2]}",
        )


def _unsupported(where: str, what: str) -> None:
    raise ConfigError(where, f"this swarmevo cannot train that yet; it needs {what}")


def paper_document(experiment: str, fitness: str, preset: str = PresetName.SMALL, seed: int = 1000) -> dict:
    """The document of a built-in arm (the short forms ``composite``/``single-a``/``single-b`` × F1/F2)."""
    if experiment not in (Experiment.COMPOSITE, *PAPER_SINGLES):
        raise ConfigError(
            "experiment", f"must be one of {(Experiment.COMPOSITE, *PAPER_SINGLES)}, got {shown(experiment)}"
        )

    def network(name: str) -> dict:
        t = TASKS[name]
        return {"inputs": list(t.inputs), "hidden": t.hidden, "outputs": t.outputs}

    if experiment != Experiment.COMPOSITE:
        tree = {
            "name": str(experiment),
            "kind": LEAF,
            "network": network(experiment),
            "fitness": str(fitness),
            "gripper": PAPER_SINGLES[experiment],
        }
    else:
        leaves = []
        for name, (grip, drives, otherwise) in PAPER_LEAVES.items():
            leaf = {
                "name": str(name),
                "kind": LEAF,
                "network": network(name),
                "fitness": {Stage.EXPLORATION: "F_ex", Stage.DECOMPOSITION: "F_de", Stage.TRANSPORTATION: "F_tr"}[name],
                "gripper": grip,
                "training": {"drives": drives, **({"otherwise": str(otherwise)} if otherwise else {})},
            }
            leaves.append(leaf)
        tree = {
            "name": str(Stage.ALLOCATION),
            "kind": ARBITRATOR,
            "network": {"hidden": TASKS[Stage.ALLOCATION].hidden},
            "fitness": str(fitness),
            "children": leaves,
        }
    return {
        "format": FORMAT,
        "name": f"{experiment}-{fitness}",
        "seed": seed,
        "preset": str(preset),
        "world": {},
        "tree": tree,
    }
