"""Worlds for SPEC §10's conditions that are more than one field: a swarm of another size at the same density.

The other conditions (failures, sensor and actuator noise, the numbers of objects) are single fields of
``WorldConfig``; ``replace_config`` sets them.
"""

from __future__ import annotations

import math

from worker.errors import ConfigError
from worker.sim.config import WorldConfig, replace_config

SAME_ARENA, SCALED_ARENA = "same", "scaled"
ARENAS = (SAME_ARENA, SCALED_ARENA)


def with_robots(config: WorldConfig, n_robots: int, arena: str = SAME_ARENA) -> WorldConfig:
    """``config`` with ``n_robots`` robots: in its own arena ("same"), or with both sides × √(N/n) and the
    nest, the decomposition area, the layout ranges and the resource and package counts scaled with it,
    so robots and objects keep ``config``'s density ("scaled"). Counts are rounded to the nearest integer."""
    if arena not in ARENAS:
        raise ConfigError("arena", f"must be one of {ARENAS}, got {arena!r}")
    if isinstance(n_robots, bool) or not isinstance(n_robots, int) or n_robots < 1:
        raise ConfigError("n_robots", f"must be a positive integer, got {n_robots!r}")
    if arena == SAME_ARENA or n_robots == config.n_robots:
        return replace_config(config, n_robots=n_robots)
    area = n_robots / config.n_robots
    s = math.sqrt(area)

    def scaled(pair):
        return (pair[0] * s, pair[1] * s)

    try:
        return replace_config(
            config,
            n_robots=n_robots,
            arena_width=config.arena_width * s,
            arena_height=config.arena_height * s,
            nest_width=config.nest_width * s,
            nest_center=scaled(config.nest_center),
            decomp_center=scaled(config.decomp_center),
            decomp_radius=config.decomp_radius * s,
            resource_x=scaled(config.resource_x),
            resource_y=scaled(config.resource_y),
            package_x=scaled(config.package_x),
            package_y=scaled(config.package_y),
            n_resources=round(config.n_resources * area),
            n_packages=round(config.n_packages * area),
        )
    except ConfigError as exc:
        raise ConfigError(
            "n_robots",
            f"{n_robots} robots at the density of {config.n_robots} make an arena "
            f"{config.arena_width * s:.2f} × {config.arena_height * s:.2f} m in which "
            f"{exc.field} {exc.message}",
        ) from None
