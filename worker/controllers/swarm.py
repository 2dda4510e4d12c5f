"""Swarm controllers built from artefacts: what turns observations into wheel speeds, gripper and subtask.

A composite controller is a tree (paper Sect. 3.2): every step the root arbitrator runs for every robot,
the child with the highest output is activated, recursively, until a leaf drives the robot. A network's
hidden state advances only on the steps it is active. The gripper is on exactly while the transportation
leaf drives (SPEC §3).
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from worker.controllers.artefact import Artefact
from worker.controllers.elman import SwarmElman
from worker.controllers.tasks import PRIMITIVES
from worker.sim import observation as ob

MOTOR_SCALE = 5.0  # left = 5·y0, right = 5·y1 (SPEC §3)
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


class Leaf:
    def __init__(self, artefact: Artefact, n: int) -> None:
        self.net = SwarmElman(artefact.genome, artefact.shape, input_columns(artefact.inputs), n)
        self.label = PRIMITIVES.index(artefact.task)

    def reset(self) -> None:
        self.net.reset()

    def run(self, obs, active, wheels, gripper, subtask) -> None:
        y = self.net.forward(obs, active)
        wheels[active] = MOTOR_SCALE * y[active, :2]
        subtask[active] = self.label
        gripper[active] = self.label == ob.TRANSPORTATION


class Arbitrator:
    def __init__(self, artefact: Artefact, n: int) -> None:
        k = artefact.outputs
        prev = tuple(f"prev_out{i}" for i in range(k))
        self.net = SwarmElman(artefact.genome, artefact.shape, input_columns(artefact.inputs, prev), n)
        self.children = [build_node(child, n) for child in artefact.children]
        self.augmented = np.zeros((n, ob.N_OBS + k))

    def reset(self) -> None:
        self.net.reset()
        for child in self.children:
            child.reset()

    def run(self, obs, active, wheels, gripper, subtask) -> None:
        aug = self.augmented
        aug[:, : ob.N_OBS] = obs
        aug[:, ob.N_OBS:] = self.net.out  # its own outputs at t−1 (kept while inactive)
        y = self.net.forward(aug, active)
        choice = np.argmax(y, axis=1)
        for k, child in enumerate(self.children):
            mask = active & (choice == k)
            if mask.any():
                child.run(obs, mask, wheels, gripper, subtask)


def build_node(artefact: Artefact, n: int):
    return Arbitrator(artefact, n) if artefact.kind == "composite" else Leaf(artefact, n)


class TreeController:
    """The composite controller: the root arbitrator with its subtree."""

    def __init__(self, artefact: Artefact, n: int) -> None:
        self.root = build_node(artefact, n)
        self.wheels = np.zeros((n, 2))
        self.gripper = np.zeros(n, dtype=np.bool_)
        self.subtask = np.zeros(n, dtype=np.int64)
        self._all = np.ones(n, dtype=np.bool_)

    def reset(self) -> None:
        self.root.reset()

    def act(self, obs):
        self.root.run(obs, self._all, self.wheels, self.gripper, self.subtask)
        return self.wheels, self.gripper, self.subtask


class SingleController:
    """One network for everything: SingleA (gripper always on), SingleB (gripper = output 3 > 0), or an
    exploration network alone (gripper off)."""

    def __init__(self, artefact: Artefact, n: int) -> None:
        self.task = artefact.task
        self.net = SwarmElman(artefact.genome, artefact.shape, input_columns(artefact.inputs), n)
        self.wheels = np.zeros((n, 2))
        self.gripper = np.full(n, artefact.task == "single-a", dtype=np.bool_)
        label = PRIMITIVES.index(artefact.task) if artefact.task in PRIMITIVES else SINGLE
        self.subtask = np.full(n, label, dtype=np.int64)

    def reset(self) -> None:
        self.net.reset()

    def act(self, obs):
        y = self.net.forward(obs)
        np.multiply(y[:, :2], MOTOR_SCALE, out=self.wheels)
        if self.task == "single-b":
            np.greater(y[:, 2], 0.0, out=self.gripper)
        return self.wheels, self.gripper, self.subtask


def controller_from_artefact(artefact: Artefact, n: int) -> SwarmController:
    if artefact.kind == "composite":
        return TreeController(artefact, n)
    if artefact.task in ("single-a", "single-b", "exploration"):
        return SingleController(artefact, n)
    raise ValueError(f"a {artefact.task} network drives robots only inside its training protocol or a "
                     "composite controller; simulate a composite artefact instead")
