"""The controllers of SPEC §3: their inputs, in order, and their sizes."""

from __future__ import annotations

from dataclasses import dataclass

from worker.names import Experiment, Stage
from worker.sim.observation import OBSERVATION_NAMES

IR = tuple(f"ir{k}" for k in range(8))
PREVIOUS_OUTPUTS = ("prev_out0", "prev_out1", "prev_out2")
"""The arbitrator's own outputs at t−1 (SPEC §3); it has as many as it has children."""


@dataclass(frozen=True)
class TaskSpec:
    name: str
    inputs: tuple[str, ...]
    hidden: int
    outputs: int


TASKS: dict[str, TaskSpec] = {
    t.name: t
    for t in (
        TaskSpec(Stage.EXPLORATION, IR + ("robot_dist", "robot_bearing"), 10, 2),
        TaskSpec(
            Stage.DECOMPOSITION,
            IR + ("decomp_bearing", "package_dist", "package_bearing", "robot_dist", "robot_bearing"),
            10,
            2,
        ),
        TaskSpec(Stage.TRANSPORTATION, IR + ("nest_bearing", "resource_dist", "resource_bearing", "holding"), 10, 2),
        TaskSpec(Stage.ALLOCATION, ("n_resources", "n_packages", "n_robots") + PREVIOUS_OUTPUTS, 10, 3),
        TaskSpec(Experiment.SINGLE_A, OBSERVATION_NAMES, 20, 2),
        TaskSpec(Experiment.SINGLE_B, OBSERVATION_NAMES, 20, 3),
    )
}
PRIMITIVES = (Stage.EXPLORATION, Stage.DECOMPOSITION, Stage.TRANSPORTATION)
"""Leaf tasks: a network that drives the robot. Its index is also the robot's subtask label."""


def allocation_inputs(n_children: int) -> tuple[str, ...]:
    """An arbitrator sees the three counts and its own previous outputs, one per child."""
    return ("n_resources", "n_packages", "n_robots") + tuple(f"prev_out{k}" for k in range(n_children))
