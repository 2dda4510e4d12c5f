"""Which controller drives each robot, each step, while a stage is trained (SPEC §4).

* exploration: the candidate exploration network everywhere, gripper off;
* decomposition: a package in camera range → the candidate, else the exploration champion;
* transportation: holding, or a free resource in range → the candidate with the gripper on, else the
  exploration champion with the gripper off;
* allocation: the composite controller, the candidate as arbitrator over the frozen champions;
* single-a / single-b: one network.
A network's hidden state advances only on the steps it drives, as in the composite controller.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from worker.controllers.artefact import Artefact, composite_artefact, elman_artefact
from worker.controllers.elman import ElmanShape
from worker.controllers.program import (
    RULE,
    RULE_ALLOCATION,
    RULE_OBJECT_IN_VIEW,
    RULE_PACKAGE_IN_VIEW,
    RULE_RESOURCE_AT_HAND,
    Node,
)
from worker.controllers.swarm import (
    ProgramController,
    SingleController,
    SwarmController,
    TreeController,
    network_node,
    tree_node,
)
from worker.controllers.tasks import PRIMITIVES, TASKS, allocation_inputs
from worker.names import Experiment, Stage

RULES = {
    "package_in_view": RULE_PACKAGE_IN_VIEW,
    "resource_at_hand": RULE_RESOURCE_AT_HAND,
    "object_in_view": RULE_OBJECT_IN_VIEW,
}
"""When a candidate drives while it is trained, besides always: a package in view; a resource held or in
view; either."""
DRIVES = ("always", *RULES)
LEAF_NODE, ARBITRATOR_NODE = "leaf", "arbitrator"
"""A TrainedNode's kinds (named apart from the program's LEAF and ARBITRATOR, its node codes)."""

STAGES = tuple(Stage)
NEEDS = {
    Stage.EXPLORATION: (),
    Stage.DECOMPOSITION: (Stage.EXPLORATION,),
    Stage.TRANSPORTATION: (Stage.EXPLORATION,),
    Stage.ALLOCATION: (Stage.EXPLORATION, Stage.DECOMPOSITION, Stage.TRANSPORTATION),
    Stage.SINGLE_A: (),
    Stage.SINGLE_B: (),
}
"""The champions each stage's protocol runs beside its candidate."""


class RuleProtocol(ProgramController):
    """The training rule of decomposition and transportation: candidate where the rule fires (a package
    in view; holding or seeing a resource), else the exploration champion."""

    def __init__(self, stage: str, candidate: Artefact, explorer: Artefact, n: int) -> None:
        rule = {Stage.DECOMPOSITION: RULE_PACKAGE_IN_VIEW, Stage.TRANSPORTATION: RULE_RESOURCE_AT_HAND}[stage]
        super().__init__(Node(RULE, (network_node(candidate), network_node(explorer)), rule=rule), n)


class RuleAllocation(ProgramController):
    """A hand-written arbitrator over a composite controller's three leaves, after the training rules, and
    reading only what an arbitrator reads (the counts): a resource in view (the held one counts) →
    transportation, else a package in view → decomposition, else exploration.

    Not the paper's method: the comparison runs it to tell how good the evolved leaves are apart from
    how well the evolved arbitrator allocates them; it sees no more than an evolved arbitrator does.
    """

    def __init__(self, composite: Artefact, n: int) -> None:
        tasks = [c.task for c in composite.children]
        if composite.kind != Experiment.COMPOSITE or tasks != list(NEEDS[Stage.ALLOCATION]):
            raise ValueError(f"needs a composite over {NEEDS[Stage.ALLOCATION]}, got {composite.kind} over {tasks}")
        leaves = tuple(network_node(c) for c in composite.children)
        super().__init__(Node(RULE, leaves, rule=RULE_ALLOCATION), n)


def candidate_artefact(
    stage: str,
    genome: np.ndarray,
    sigma: float,
    frozen: dict[str, Artefact],
    hidden: int | None = None,
    provenance: dict | None = None,
) -> Artefact:
    """The artefact a candidate genome of ``stage`` becomes (composite for allocation)."""
    if stage == Stage.ALLOCATION:
        children = [frozen[name] for name in NEEDS[Stage.ALLOCATION]]
        return composite_artefact(genome, sigma, children, provenance, hidden=hidden or 10)
    return elman_artefact(stage, genome, sigma, provenance, hidden=hidden)


def protocol(stage: str, candidate: Artefact, frozen: dict[str, Artefact], n: int) -> SwarmController:
    if stage == Stage.EXPLORATION or stage in (Experiment.SINGLE_A, Experiment.SINGLE_B):
        return SingleController(candidate, n)
    if stage in (Stage.DECOMPOSITION, Stage.TRANSPORTATION):
        return RuleProtocol(stage, candidate, frozen[Stage.EXPLORATION], n)
    if stage == Stage.ALLOCATION:
        return TreeController(candidate, n)
    raise ValueError(f"unknown stage {stage!r}; expected one of {STAGES}")


@dataclass(frozen=True)
class TrainedNode:
    """A node of a task tree as its stage trains it, for trees beyond the paper's (experiment documents):
    the candidate's network, the frozen champions it picks among (an arbitrator), and when it drives.
    The paper's own stages keep their names' protocols above; this one is read from data."""

    kind: str
    task: str
    """A leaf's task (its SPEC §3 inputs and outputs, its gripper); Stage.ALLOCATION for an arbitrator."""
    hidden: int
    children: tuple[str, ...] = ()
    """An arbitrator's children by stage name, in the order of its outputs."""
    drives: str = "always"
    otherwise: str | None = None
    """The stage whose frozen champion drives where ``drives`` does not hold."""
    inputs: tuple[str, ...] = ()
    """A leaf's observations by name; () for its task's SPEC §3 inputs."""

    def __post_init__(self) -> None:
        if self.kind not in (LEAF_NODE, ARBITRATOR_NODE):
            raise ValueError(f"kind must be {LEAF_NODE!r} or {ARBITRATOR_NODE!r}, got {self.kind!r}")
        if self.kind == LEAF_NODE and (self.task not in PRIMITIVES or self.children):
            raise ValueError(f"a leaf is one of {PRIMITIVES} without children, got {self.task!r}")
        if self.kind == ARBITRATOR_NODE and len(self.children) < 2:
            raise ValueError("an arbitrator picks among at least two children")
        if self.drives not in DRIVES or (self.drives == "always") != (self.otherwise is None):
            raise ValueError(f"drives must be one of {DRIVES}, with otherwise set exactly when it is not always")

    @property
    def needs(self) -> tuple[str, ...]:
        return self.children + ((self.otherwise,) if self.otherwise else ())

    @property
    def shape(self) -> ElmanShape:
        if self.kind == ARBITRATOR_NODE:
            return ElmanShape(len(allocation_inputs(len(self.children))), self.hidden, len(self.children))
        spec = TASKS[self.task]
        return ElmanShape(len(self.inputs or spec.inputs), self.hidden, spec.outputs)


def node_candidate(
    node: TrainedNode, genome: np.ndarray, sigma: float, frozen: dict[str, Artefact], provenance: dict | None = None
) -> Artefact:
    if node.kind == ARBITRATOR_NODE:
        return composite_artefact(genome, sigma, [frozen[c] for c in node.children], provenance, hidden=node.hidden)
    return elman_artefact(node.task, genome, sigma, provenance, hidden=node.hidden, inputs=node.inputs or None)


def node_protocol(node: TrainedNode, candidate: Artefact, frozen: dict[str, Artefact], n: int) -> SwarmController:
    """The candidate's subtree where ``drives`` holds, else the frozen ``otherwise`` (SPEC §4's rules as data)."""
    mine = tree_node(candidate)
    if node.otherwise is None:
        return ProgramController(mine, n)
    return ProgramController(Node(RULE, (mine, tree_node(frozen[node.otherwise])), rule=RULES[node.drives]), n)
