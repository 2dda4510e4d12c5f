"""Small worlds with hand-placed layouts, for the physical invariants of SPEC §9."""

from __future__ import annotations

import math

import numpy as np

from worker.sim.config import WorldConfig
from worker.sim.layout import Layout
from worker.sim.world import World


def layout(robots, resources=(), packages=()) -> Layout:
    """robots: (x, y, heading) triples; resources: (x, y); packages: (x, y, angle)."""
    r = np.array(robots, dtype=float).reshape(-1, 3)
    res = np.array(resources, dtype=float).reshape(-1, 2)
    pk = np.array(packages, dtype=float).reshape(-1, 3)
    return Layout(r[:, :2].copy(), r[:, 2].copy(), res, pk[:, :2].copy(), pk[:, 2].copy())


def small_world(robots, resources=(), packages=(), seed=0, **config) -> tuple[World, np.ndarray]:
    lay = layout(robots, resources, packages)
    c = WorldConfig(
        n_robots=len(lay.robot_pos), n_resources=len(lay.resource_pos), n_packages=len(lay.package_pos), **config
    )
    w = World(c)
    obs = w.reset(seed, layout=lay)
    return w, obs


def idle(n: int):
    return np.zeros((n, 2)), np.zeros(n, dtype=bool), np.zeros(n, dtype=np.int64)


def steer_to(world: World, target, speed: float = 5.0, gain: float = 6.0) -> np.ndarray:
    """Wheel speeds that turn each robot towards ``target`` (one point or one per robot) and drive."""
    p = world.robot_pos
    t = np.broadcast_to(np.asarray(target, dtype=float), p.shape)
    err = np.arctan2(t[:, 1] - p[:, 1], t[:, 0] - p[:, 0]) - world.robot_angle
    err = (err + math.pi) % (2 * math.pi) - math.pi
    v = speed * np.clip(np.cos(err), 0.0, 1.0)
    w = np.clip(gain * err, -8.0, 8.0) * world.config.wheel_base / 2
    return np.stack([v - w, v + w], axis=1)
