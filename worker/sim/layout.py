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

    field = _FieldPlacement(c, rng)
    package_pos = np.empty((c.n_packages, 2))
    package_angle = np.empty(c.n_packages)
    packages = field.place(
        "n_packages",
        c.n_packages,
        "packages",
        c.package_gap,
        c.package_x,
        c.package_y,
        c.decomp_radius + c.package_area_clearance + c.package_bound,
        c.package_bound,
    )
    for j, (x, y) in enumerate(packages):
        package_pos[j] = x, y
        package_angle[j] = rng.uniform(-math.pi, math.pi)  # drawn before the next package's position

    resource_pos = np.empty((c.n_resources, 2))
    resources = field.place(
        "n_resources",
        c.n_resources,
        "resources",
        c.object_gap,
        c.resource_x,
        c.resource_y,
        c.decomp_radius + c.resource_radius,
        c.resource_radius,
    )
    for j, (x, y) in enumerate(resources):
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


class _FieldPlacement:
    """The field's objects, one kind after the other (packages, then resources): each drawn uniformly in its
    box until it is clear of the decomposition area and, by its gap, of every object placed before it; at
    most ``placement_attempts`` draws per kind. (The robots are placed apart: in the nest, against each
    other only.)"""

    def __init__(self, config: WorldConfig, rng: np.random.Generator) -> None:
        self._c = config
        self._rng = rng
        self._placed: list[tuple[float, float, float]] = []  # (x, y, bounding radius) of field objects

    def place(self, name, count, noun, gap, x_range, y_range, area_distance, radius):
        """Yield ``count`` positions; ``area_distance``: the least distance from the area's centre;
        ``radius``: the object's bounding radius. The caller may draw between two positions."""
        c, rng = self._c, self._rng
        dcx, dcy = c.decomp_center
        attempts = 0
        for _ in range(count):
            while True:
                attempts += 1
                if attempts > c.placement_attempts:
                    raise PlacementError(
                        name, f"could not place {count} {noun} {gap} m apart in {c.placement_attempts} attempts"
                    )
                x = rng.uniform(*x_range)
                y = rng.uniform(*y_range)
                if math.hypot(x - dcx, y - dcy) < area_distance:
                    continue
                if any(math.hypot(x - px, y - py) < pr + radius + gap for px, py, pr in self._placed):
                    continue
                break
            self._placed.append((x, y, radius))
            yield x, y
