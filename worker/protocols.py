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


class RuleProtocol:
    """The training rule of decomposition and transportation: candidate where the rule fires, else the
    exploration champion."""

    def __init__(self, stage: str, candidate: Artefact, explorer: Artefact, n: int) -> None:
        self.stage = stage
        self.candidate = Leaf(candidate, n)
        self.explorer = Leaf(explorer, n)
        self.wheels = np.zeros((n, 2))
        self.gripper = np.zeros(n, dtype=np.bool_)
        self.subtask = np.zeros(n, dtype=np.int64)

    def reset(self) -> None:
        self.candidate.reset()
        self.explorer.reset()

    def act(self, obs: np.ndarray):
        if self.stage == "decomposition":
            fire = obs[:, ob.N_PACKAGES] > 0
        else:
            fire = (obs[:, ob.HOLDING] > 0) | (obs[:, ob.N_RESOURCES] > 0)
        if fire.any():
            self.candidate.run(obs, fire, self.wheels, self.gripper, self.subtask)
        rest = ~fire
        if rest.any():
            self.explorer.run(obs, rest, self.wheels, self.gripper, self.subtask)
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
