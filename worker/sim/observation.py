"""The sensor vector every robot gets each step, in the order of SPEC §3's SingleA input list.

Each controller reads a subset of these columns by name, so the world computes the union once.
"""

from __future__ import annotations

from worker.names import Stage

OBSERVATION_NAMES: tuple[str, ...] = (
    "ir0",
    "ir1",
    "ir2",
    "ir3",
    "ir4",
    "ir5",
    "ir6",
    "ir7",
    "robot_dist",
    "robot_bearing",
    "package_dist",
    "package_bearing",
    "resource_dist",
    "resource_bearing",
    "nest_bearing",
    "decomp_bearing",
    "holding",
    "n_resources",
    "n_packages",
    "n_robots",
)
OBS_INDEX: dict[str, int] = {name: i for i, name in enumerate(OBSERVATION_NAMES)}

IR0 = 0
N_IR = 8  # the rays, ir0 … ir7 (SPEC §3; a config with another count is refused)
ROBOT_DIST, ROBOT_BEARING = 8, 9
PACKAGE_DIST, PACKAGE_BEARING = 10, 11
RESOURCE_DIST, RESOURCE_BEARING = 12, 13
NEST_BEARING, DECOMP_BEARING = 14, 15
HOLDING = 16
N_RESOURCES, N_PACKAGES, N_ROBOTS = 17, 18, 19
N_OBS = len(OBSERVATION_NAMES)

# Subtask labels, used for accounting, trajectories and colours (paper Fig. 7).
EXPLORATION, DECOMPOSITION, TRANSPORTATION = 0, 1, 2
SUBTASK_NAMES: tuple[str, ...] = (Stage.EXPLORATION, Stage.DECOMPOSITION, Stage.TRANSPORTATION)

# Resource slot states.
UNBORN, FREE, HELD, COLLECTED = 0, 1, 2, 3
