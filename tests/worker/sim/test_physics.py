"""SPEC §9.1–9.3: packages need cooperation, the barrier, containment."""

import math

import numpy as np

from tests.worker.sim.helpers import idle, small_world, steer_to
from worker.seeding import generator
from worker.sim import observation as ob

NEST_IDLE = (5.0, 35.0, 0.0)  # a robot parked in the nest, out of the way


def _push(n_pushers: int, seconds: float = 5.0) -> float:
    ys = [20.0] if n_pushers == 1 else [19.7, 20.3]
    # A 1 m run-up, enough to reach full speed (20 N on 1 kg) before the impact.
    robots = [(28.0, y, 0.0) for y in ys[:n_pushers]] + [NEST_IDLE]
    w, _ = small_world(robots, packages=[(30.0, 20.0, 0.0)])
    wheels, grip, sub = idle(len(robots))
    wheels[:n_pushers] = 5.0
    for _ in range(int(seconds / w.config.dt)):
        w.step(wheels, grip, sub)
    return math.dist(w.pkg_pos[0], (30.0, 20.0))


def test_one_robot_cannot_move_a_package_even_ramming_it():
    assert _push(1) < 0.05


def test_two_robots_side_by_side_move_a_package():
    assert _push(2) > 1.0


def test_no_package_is_pushed_into_the_nest():
    # Six robots ram a package against the bollards for 10 s.
    robots = [(14.5, 18.8 + 0.6 * k, math.pi) for k in range(5)] + [NEST_IDLE]
    w, _ = small_world(robots, packages=[(12.0, 20.0, 0.3)])
    wheels, grip, sub = idle(len(robots))
    lowest = math.inf
    for _ in range(500):
        wheels[:5] = steer_to(w, (0.0, 20.0))[:5]
        w.step(wheels, grip, sub)
        lowest = min(lowest, w.pkg_pos[0, 0])
    assert lowest > w.config.nest_width
    assert w.pkg_alive[0] and w.packages_unpacked == 0
    # and the robots did push it all the way to the barrier
    assert lowest < w.config.nest_width + 1.2


def test_robots_driving_at_the_nest_pass_the_bollards_with_their_resource():
    rng = generator(123)
    trials, passed, carried = 40, 0, 0
    for _ in range(trials):
        x, y = rng.uniform(12.0, 58.0), rng.uniform(1.0, 39.0)
        heading = math.atan2(20.0 - y, 5.0 - x)
        res = (x + 0.4 * math.cos(heading), y + 0.4 * math.sin(heading))
        w, _ = small_world([(x, y, heading)], resources=[res])
        wheels, grip, sub = idle(1)
        grip[:] = True
        for _ in range(1200):
            wheels[:] = steer_to(w, (5.0, 20.0))
            w.step(wheels, grip, sub)
            if w.robot_pos[0, 0] < w.config.nest_width - 1.0:
                break
        passed += w.robot_pos[0, 0] < w.config.nest_width - 1.0
        carried += w.resources_collected == 1
    assert passed >= 0.9 * trials
    assert carried >= 0.9 * trials


def test_nothing_leaves_the_arena_at_full_speed():
    c_robots = []
    rng = generator(5)
    for _ in range(20):
        c_robots.append((rng.uniform(12, 58), rng.uniform(2, 38), rng.uniform(-math.pi, math.pi)))
    resources = [(30.0, 0.3), (59.7, 20.0), (30.0, 39.7), (40.0, 0.4)]
    w, _ = small_world(c_robots, resources=resources)
    c = w.config
    wheels, grip, sub = idle(len(c_robots))
    wheels[:] = 5.0
    grip[::2] = True
    for step in range(1500):
        if step % 100 == 50:
            grip[:] = ~grip  # drop whatever is held, wherever the robot is: at walls too
        w.step(wheels, grip, sub)
        for pos, r in ((w.robot_pos, c.robot_radius), (w.res_pos[w.res_state == ob.FREE], c.resource_radius)):
            assert np.all(pos[:, 0] > -0.5 * r) and np.all(pos[:, 0] < c.arena_width + 0.5 * r)
            assert np.all(pos[:, 1] > -0.5 * r) and np.all(pos[:, 1] < c.arena_height + 0.5 * r)
    # they kept ramming the walls all along
    near_wall = (np.minimum(w.robot_pos, [c.arena_width, c.arena_height] - w.robot_pos) < 0.5).any(axis=1)
    assert near_wall.sum() >= 10


def test_straight_run_into_a_wall_does_not_tunnel():
    robots = [(50.0, 20.0, 0.0), (10.5, 2.0, -math.pi / 2)]
    w, _ = small_world(robots)
    wheels, grip, sub = idle(2)
    wheels[:] = 5.0
    for _ in range(300):
        w.step(wheels, grip, sub)
    assert 59.0 < w.robot_pos[0, 0] < 60.0
    assert 0.0 < w.robot_pos[1, 1] < 1.0
