"""Trajectories: what the world looked like every k steps, for replays and pictures (paper Fig. 7)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from worker.names import Stage
from worker.sim import observation as ob
from worker.sim.config import WorldConfig
from worker.sim.world import World


@dataclass(frozen=True)
class Frame:
    step: int
    robots: np.ndarray  # (n, 3): x, y, heading
    subtask: np.ndarray  # (n,) subtask labels
    holding: np.ndarray  # (n,) bool
    resources: np.ndarray  # (k, 2) free and held single resources
    packages: np.ndarray  # (m, 3): x, y, angle of the packages not yet unpacked
    collected: int
    unpacked: int

    def as_dict(self) -> dict:
        return {
            "step": self.step,
            "robots": np.round(self.robots, 4).tolist(),
            "subtask": self.subtask.tolist(),
            "holding": self.holding.tolist(),
            "resources": np.round(self.resources, 4).tolist(),
            "packages": np.round(self.packages, 4).tolist(),
            "collected": self.collected,
            "unpacked": self.unpacked,
        }


def capture(world: World, subtask: np.ndarray) -> Frame:
    visible = (world.res_state == ob.FREE) | (world.res_state == ob.HELD)
    alive = world.pkg_alive
    return Frame(
        step=world.step_count,
        robots=np.column_stack([world.robot_pos, world.robot_angle]).copy(),
        subtask=np.asarray(subtask, dtype=np.int64).copy(),
        holding=world.holding >= 0,
        resources=world.res_pos[visible].copy(),
        packages=np.column_stack([world.pkg_pos[alive], world.pkg_angle[alive]]),
        collected=world.resources_collected,
        unpacked=world.packages_unpacked,
    )


@dataclass
class Trajectory:
    """Frames of one episode, recorded every ``every`` steps, with the world geometry to draw them."""

    config: WorldConfig
    every: int
    frames: list[Frame] = field(default_factory=list)

    def record(self, world: World, subtask: np.ndarray) -> None:
        if world.step_count % self.every == 0:
            self.frames.append(capture(world, subtask))

    def as_dict(self) -> dict:
        c = self.config
        return {
            "every": self.every,
            "dt": c.dt,
            "arena": [c.arena_width, c.arena_height],
            "nest_width": c.nest_width,
            Stage.DECOMPOSITION: {"center": list(c.decomp_center), "radius": c.decomp_radius},
            "robot_radius": c.robot_radius,
            "resource_radius": c.resource_radius,
            "package_side": c.package_side,
            "bollards": {"x": c.nest_width, "y": list(c.bollard_ys), "radius": c.bollard_radius},
            "subtasks": list(ob.SUBTASK_NAMES),
            "frames": [f.as_dict() for f in self.frames],
        }
