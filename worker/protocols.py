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
from worker.controllers.swarm import SingleController, SwarmController, TreeController, Leaf
from worker.sim import observation as ob

STAGES = ("exploration", "decomposition", "transportation", "allocation", "single-a", "single-b")
NEEDS = {
    "exploration": (),
    "decomposition": ("exploration",),
    "transportation": ("exploration",),
    "allocation": ("exploration", "decomposition", "transportation"),
    "single-a": (),
    "single-b": (),
}
"""The champions each stage's protocol runs beside its candidate."""


def package_in_view(obs: np.ndarray) -> np.ndarray:
    return obs[:, ob.N_PACKAGES] > 0


def resource_at_hand(obs: np.ndarray) -> np.ndarray:
    return (obs[:, ob.HOLDING] > 0) | (obs[:, ob.N_RESOURCES] > 0)


RULES = {"decomposition": package_in_view, "transportation": resource_at_hand}
"""Where the training protocol of a stage hands the robot to its candidate (SPEC §4)."""


class _Swarm:
    def __init__(self, n: int) -> None:
        self.wheels = np.zeros((n, 2))
        self.gripper = np.zeros(n, dtype=np.bool_)
        self.subtask = np.zeros(n, dtype=np.int64)

    def drive(self, leaf: Leaf, obs: np.ndarray, mask: np.ndarray) -> None:
        if mask.any():
            leaf.run(obs, mask, self.wheels, self.gripper, self.subtask)


class RuleProtocol(_Swarm):
    """The training rule of decomposition and transportation: candidate where the rule fires, else the
    exploration champion."""

    def __init__(self, stage: str, candidate: Artefact, explorer: Artefact, n: int) -> None:
        super().__init__(n)
        self.rule = RULES[stage]
        self.candidate = Leaf(candidate, n)
        self.explorer = Leaf(explorer, n)

    def reset(self) -> None:
        self.candidate.reset()
        self.explorer.reset()

    def act(self, obs: np.ndarray):
        fire = self.rule(obs)
        self.drive(self.candidate, obs, fire)
        self.drive(self.explorer, obs, ~fire)
        return self.wheels, self.gripper, self.subtask


def resource_in_view(obs: np.ndarray) -> np.ndarray:
    """A resource in the camera, the held one included (SPEC v2): what an arbitrator can see."""
    return obs[:, ob.N_RESOURCES] > 0


class RuleAllocation(_Swarm):
    """A hand-written arbitrator over a composite controller's three leaves, from the training rules, and
    from the arbitrator's own inputs only (the counts): a resource in view (the held one counts) →
    transportation, else a package in view → decomposition, else exploration.

    Not the paper's method: the comparison runs it to tell how good the evolved leaves are apart from
    how well the evolved arbitrator allocates them; it sees no more than an evolved arbitrator does.
    """

    def __init__(self, composite: Artefact, n: int) -> None:
        super().__init__(n)
        tasks = [c.task for c in composite.children]
        if composite.kind != "composite" or tasks != list(NEEDS["allocation"]):
            raise ValueError(f"needs a composite over {NEEDS['allocation']}, got {composite.kind} over {tasks}")
        self.explorer, self.decomposer, self.transporter = (Leaf(c, n) for c in composite.children)

    def reset(self) -> None:
        for leaf in (self.explorer, self.decomposer, self.transporter):
            leaf.reset()

    def act(self, obs: np.ndarray):
        transport = resource_in_view(obs)
        decompose = package_in_view(obs) & ~transport
        self.drive(self.transporter, obs, transport)
        self.drive(self.decomposer, obs, decompose)
        self.drive(self.explorer, obs, ~(transport | decompose))
        return self.wheels, self.gripper, self.subtask


def candidate_artefact(stage: str, genome: np.ndarray, sigma: float, frozen: dict[str, Artefact],
                       hidden: int | None = None, provenance: dict | None = None) -> Artefact:
    """The artefact a candidate genome of ``stage`` becomes (composite for allocation)."""
    if stage == "allocation":
        children = [frozen[name] for name in NEEDS["allocation"]]
        return composite_artefact(genome, sigma, children, provenance, hidden=hidden or 10)
    return elman_artefact(stage, genome, sigma, provenance, hidden=hidden)


def protocol(stage: str, candidate: Artefact, frozen: dict[str, Artefact], n: int) -> SwarmController:
    if stage == "exploration" or stage in ("single-a", "single-b"):
        return SingleController(candidate, n)
    if stage in ("decomposition", "transportation"):
        return RuleProtocol(stage, candidate, frozen["exploration"], n)
    if stage == "allocation":
        return TreeController(candidate, n)
    raise ValueError(f"unknown stage {stage!r}; expected one of {STAGES}")
