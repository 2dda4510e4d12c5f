"""A hand-written reference policy (SPEC §9.7): it shows the task is solvable in this world.

Each robot, in order of priority:
  1. holding a resource → drive home through the nearest bollard gap (transportation);
  2. a free resource close by → drive onto it with the gripper on (transportation);
  3. a package in camera range → get behind it, on the side away from the decomposition area, then
     push it towards the area (decomposition);
  4. otherwise → drive to a random waypoint in the field, steering away from close obstacles (exploration).
It reads the world's state, but only what lies within camera range of each robot.
"""

from __future__ import annotations

import numpy as np

from worker import portable_math as pm
from worker.sim import observation as ob
from worker.sim.world import World


class ScriptedPolicy:
    resource_reach = 4.0
    """A free resource this close wins over a package."""
    push_clearance = 0.45
    """Gap kept between a package's bounding circle and the robot behind it."""

    def __init__(self, world: World, rng: np.random.Generator) -> None:
        self.world = world
        self.rng = rng
        c = world.config
        self.c = c
        n = c.n_robots
        self.waypoint = self._random_points(n)
        self.wheels = np.zeros((n, 2))
        self.gripper = np.zeros(n, dtype=np.bool_)
        self.subtask = np.zeros(n, dtype=np.int64)

    def _random_points(self, k: int) -> np.ndarray:
        c = self.c
        x = self.rng.uniform(c.nest_width + 2.0, c.arena_width - 1.0, k)
        y = self.rng.uniform(1.0, c.arena_height - 1.0, k)
        return np.stack([x, y], axis=1)

    def act(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        w, c = self.world, self.c
        p = w.robot_pos
        th = w.robot_angle
        n = len(p)
        target = self.waypoint.copy()
        speed = np.full(n, c.max_wheel_speed)
        subtask = np.full(n, ob.EXPLORATION, dtype=np.int64)
        gripper = np.zeros(n, dtype=np.bool_)

        # 4. exploration: new waypoint on arrival
        arrived = pm.hypot(*(self.waypoint - p).T) < 2.0
        if arrived.any():
            self.waypoint[arrived] = self._random_points(int(arrived.sum()))
            target[arrived] = self.waypoint[arrived]

        # 3. packages in camera range
        alive = np.flatnonzero(w.pkg_alive)
        if alive.size:
            d = pm.hypot(p[:, None, 0] - w.pkg_pos[None, alive, 0], p[:, None, 1] - w.pkg_pos[None, alive, 1])
            nearest = alive[np.argmin(d, axis=1)]
            seen = d.min(axis=1) <= c.camera_range
            centre = w.pkg_pos[nearest]
            to_area = np.asarray(c.decomp_center) - centre
            u = to_area / np.maximum(pm.hypot(*to_area.T), 1e-9)[:, None]
            rel = p - centre
            along = np.sum(rel * u, axis=1)
            perp = np.stack([-u[:, 1], u[:, 0]], axis=1)
            side = np.sum(rel * perp, axis=1)
            back = c.package_bound + c.robot_radius + self.push_clearance
            behind = centre - u * back
            aligned = (along < -c.package_side * 0.5) & (np.abs(side) < c.package_side * 0.45)
            # In front or beside: go round on the near side, well clear of the package.
            detour = centre + perp * (np.sign(side) + (side == 0))[:, None] * (back + 0.6) - u * 0.5
            in_front = along > -c.package_side * 0.5
            goal = np.where(in_front[:, None], detour, behind)
            goal = np.where(aligned[:, None], centre + u * 3.0, goal)
            target = np.where(seen[:, None], goal, target)
            subtask[seen] = ob.DECOMPOSITION

        # 2. a free resource close by
        free = np.flatnonzero(w.res_state == ob.FREE)
        if free.size:
            d = pm.hypot(p[:, None, 0] - w.res_pos[None, free, 0], p[:, None, 1] - w.res_pos[None, free, 1])
            nearest = free[np.argmin(d, axis=1)]
            close = (d.min(axis=1) <= self.resource_reach) & (w.holding < 0)
            target[close] = w.res_pos[nearest[close]]
            subtask[close] = ob.TRANSPORTATION
            gripper[close] = True
            speed[close] = np.minimum(c.max_wheel_speed, 1.0 + 3.0 * d.min(axis=1)[close])

        # 1. holding: home through the gap nearest to the robot's row
        hold = w.holding >= 0
        if hold.any():
            # Gaps are centred between bollards, at whole multiples of the spacing.
            gap_y = np.round(p[hold, 1] / c.bollard_spacing) * c.bollard_spacing
            gap_y = np.clip(gap_y, c.bollard_spacing, c.arena_height - c.bollard_spacing)
            target[hold] = np.stack([np.full(gap_y.shape, c.nest_width - 2.0), gap_y], axis=1)
            subtask[hold] = ob.TRANSPORTATION
            gripper[hold] = True

        err = pm.arctan2(target[:, 1] - p[:, 1], target[:, 0] - p[:, 0]) - th
        err = (err + np.pi) % (2 * np.pi) - np.pi
        forward = speed * np.clip(pm.cos(err), 0.0, 1.0) ** 2
        turn = np.clip(4.0 * err, -8.0, 8.0)  # rad/s

        # Steer away from whatever the front rays see, except when pushing or gripping on purpose.
        avoid = subtask == ob.EXPLORATION
        front = obs[:, ob.IR0]
        left_near = np.minimum(obs[:, ob.IR0 + 1], obs[:, ob.IR0 + 2])
        right_near = np.minimum(obs[:, ob.IR0 + 7], obs[:, ob.IR0 + 6])
        blocked = avoid & (np.minimum(front, np.minimum(left_near, right_near)) < 0.2)
        turn = np.where(blocked, np.where(left_near < right_near, -6.0, 6.0), turn)
        forward = np.where(blocked, 0.3 * forward, forward)

        half = 0.5 * c.wheel_base * turn
        self.wheels[:, 0] = forward - half
        self.wheels[:, 1] = forward + half
        self.gripper[:] = gripper
        self.subtask[:] = subtask
        return self.wheels, self.gripper, self.subtask
