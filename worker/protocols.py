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

import numpy as np

from worker.controllers.artefact import Artefact, composite_artefact, elman_artefact
from worker.controllers.program import RULE, RULE_ALLOCATION, RULE_PACKAGE_IN_VIEW, RULE_RESOURCE_AT_HAND, Node
from worker.controllers.swarm import (ProgramController, SingleController, SwarmController, TreeController,
                                      network_node)
from worker.names import Experiment, Stage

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


def candidate_artefact(stage: str, genome: np.ndarray, sigma: float, frozen: dict[str, Artefact],
                       hidden: int | None = None, provenance: dict | None = None) -> Artefact:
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
