"""Random initial layouts (SPEC §1 placement), drawn by rejection sampling from one generator."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from worker import portable_math
from worker.errors import PlacementError
from worker.sim.config import WorldConfig


@dataclass(frozen=True)
class Layout:
    """Where everything starts. Arrays are read-only."""

    robot_pos: np.ndarray  # (n_robots, 2)
    robot_angle: np.ndarray  # (n_robots,)
    resource_pos: np.ndarray  # (n_resources, 2)
    package_pos: np.ndarray  # (n_packages, 2)
    package_angle: np.ndarray  # (n_packages,)


def sample_layout(config: WorldConfig, rng: np.random.Generator) -> Layout:
    """Draw a layout satisfying every placement rule, or raise PlacementError naming the crowded field."""
    c = config
    dcx, dcy = c.decomp_center

    placed: list[tuple[float, float, float]] = []  # (x, y, bounding radius) of field objects
    package_pos = np.empty((c.n_packages, 2))
    package_angle = np.empty(c.n_packages)
    attempts = 0
    for j in range(c.n_packages):
        while True:
            attempts += 1
            if attempts > c.placement_attempts:
                raise PlacementError(
                    "n_packages",
                    f"could not place {c.n_packages} packages "
                    f"{c.package_gap} m apart in {c.placement_attempts} attempts",
                )
            x = rng.uniform(*c.package_x)
            y = rng.uniform(*c.package_y)
            if math.hypot(x - dcx, y - dcy) < c.decomp_radius + c.package_area_clearance + c.package_bound:
                continue
            if any(math.hypot(x - px, y - py) < pr + c.package_bound + c.package_gap for px, py, pr in placed):
                continue
            break
        placed.append((x, y, c.package_bound))
        package_pos[j] = x, y
        package_angle[j] = rng.uniform(-math.pi, math.pi)

    resource_pos = np.empty((c.n_resources, 2))
    attempts = 0
    for j in range(c.n_resources):
        while True:
            attempts += 1
            if attempts > c.placement_attempts:
                raise PlacementError(
                    "n_resources",
                    f"could not place {c.n_resources} resources "
                    f"{c.object_gap} m apart in {c.placement_attempts} attempts",
                )
            x = rng.uniform(*c.resource_x)
            y = rng.uniform(*c.resource_y)
            if math.hypot(x - dcx, y - dcy) < c.decomp_radius + c.resource_radius:
                continue
            if any(math.hypot(x - px, y - py) < pr + c.resource_radius + c.object_gap for px, py, pr in placed):
                continue
            break
        placed.append((x, y, c.resource_radius))
        resource_pos[j] = x, y

    robot_pos = np.empty((c.n_robots, 2))
    margin = c.robot_radius + c.robot_gap
    x_hi = c.nest_width - c.bollard_radius - margin
    attempts = 0
    for j in range(c.n_robots):
        while True:
            attempts += 1
            if attempts > c.placement_attempts:
                raise PlacementError(
                    "n_robots", f"could not place {c.n_robots} robots in the nest in {c.placement_attempts} attempts"
                )
            x = rng.uniform(margin, x_hi)
            y = rng.uniform(margin, c.arena_height - margin)
            if (
                j
                and np.min(portable_math.hypot(robot_pos[:j, 0] - x, robot_pos[:j, 1] - y))
                < 2 * c.robot_radius + c.robot_gap
            ):
                continue
            break
        robot_pos[j] = x, y
    robot_angle = rng.uniform(-math.pi, math.pi, size=c.n_robots)

    for a in (robot_pos, robot_angle, resource_pos, package_pos, package_angle):
        a.setflags(write=False)
    return Layout(robot_pos, robot_angle, resource_pos, package_pos, package_angle)
