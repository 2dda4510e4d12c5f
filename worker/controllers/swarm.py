"""Swarm controllers built from artefacts: what turns observations into wheel speeds, gripper and subtask.

A composite controller is a tree (paper Sect. 3.2): every step the root arbitrator runs for every robot,
the child with the highest output is activated, recursively, until a leaf drives the robot. A network's
hidden state advances only on the steps it is active. The gripper is on exactly while the transportation
leaf drives (SPEC §3). Every controller here compiles to one ``Program`` (``program.py``).
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from worker.controllers.artefact import Artefact
from worker.controllers.program import ARBITRATOR, GRIP_OFF, GRIP_ON, GRIP_OUTPUT, LEAF, Node, Program
from worker.controllers.tasks import PRIMITIVES
from worker.names import Experiment, Stage
from worker.sim import observation as ob

SINGLE = 3
"""Subtask label of a robot driven by a single network, which has no subtasks."""


class SwarmController(Protocol):
    def reset(self) -> None: ...

    def act(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(wheels n×2, gripper n bool, subtask n int) for the observation matrix ``obs``."""
        ...


def input_columns(names: tuple[str, ...], extra: tuple[str, ...] = ()) -> np.ndarray:
    """Column indices of ``names`` in the observation matrix, optionally extended by ``extra`` columns."""
    index = dict(ob.OBS_INDEX)
    index.update({name: ob.N_OBS + k for k, name in enumerate(extra)})
    return np.array([index[name] for name in names], dtype=np.int64)


def network_node(
    artefact: Artefact,
    kind: int = LEAF,
    grip: int | None = None,
    label: int | None = None,
    children: tuple[Node, ...] = (),
) -> Node:
    extra = tuple(f"prev_out{i}" for i in range(artefact.outputs)) if kind == ARBITRATOR else ()
    if label is None:
        label = PRIMITIVES.index(artefact.task) if artefact.task in PRIMITIVES else 0
    if grip is None:
        grip = GRIP_ON if label == ob.TRANSPORTATION else GRIP_OFF
    return Node(kind, children, artefact.genome, artefact.shape, input_columns(artefact.inputs, extra), label, grip)


def tree_node(artefact: Artefact) -> Node:
    """A composite artefact as a tree of nodes; a leaf drives with the gripper on exactly while it is the
    transportation leaf (SPEC §3)."""
    if artefact.kind == Experiment.COMPOSITE:
        return network_node(artefact, ARBITRATOR, children=tuple(tree_node(c) for c in artefact.children))
    return network_node(artefact)


class ProgramController:
    """A swarm controller compiled into one ``Program``: one call per step, whatever the tree."""

    def __init__(self, root: Node, n: int) -> None:
        self.program = Program(root, n)

    def reset(self) -> None:
        self.program.reset()

    def act(self, obs):
        return self.program.run(obs)


class TreeController(ProgramController):
    """The composite controller: the root arbitrator with its subtree."""

    def __init__(self, artefact: Artefact, n: int) -> None:
        super().__init__(tree_node(artefact), n)


class SingleController(ProgramController):
    """One network for everything: SingleA (gripper always on), SingleB (gripper = output 3 > 0), or an
    exploration network alone (gripper off)."""

    def __init__(self, artefact: Artefact, n: int) -> None:
        self.task = artefact.task
        grip = {Experiment.SINGLE_A: GRIP_ON, Experiment.SINGLE_B: GRIP_OUTPUT}.get(artefact.task, GRIP_OFF)
        label = PRIMITIVES.index(artefact.task) if artefact.task in PRIMITIVES else SINGLE
        super().__init__(network_node(artefact, grip=grip, label=label), n)


def controller_from_artefact(artefact: Artefact, n: int) -> SwarmController:
    if artefact.kind == Experiment.COMPOSITE:
        return TreeController(artefact, n)
    if artefact.task in (Stage.SINGLE_A, Stage.SINGLE_B, Stage.EXPLORATION):
        return SingleController(artefact, n)
    raise ValueError(
        f"a {artefact.task} network drives robots only inside its training protocol or a "
        "composite controller; simulate a composite artefact instead"
    )
