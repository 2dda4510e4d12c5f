"""SPEC §9.5 and the §5 accounting: unpacking, collection counted once, the D terms and R."""

import math

import numpy as np
import pytest

from tests.worker.sim.helpers import idle, small_world, steer_to
from worker.sim import observation as ob
from worker.sim import space_builder


def test_package_entering_the_area_becomes_seven_resources_in_the_same_step():
    # Two robots push a package towards the area; record the step its centre crosses the edge.
    robots = [(43.0, 19.7, 0.0), (43.0, 20.3, 0.0), (5.0, 5.0, 0.0)]
    w, _ = small_world(robots, packages=[(44.9, 20.0, 0.0)])
    c = w.config
    wheels, grip, sub = idle(3)
    wheels[:2] = 5.0
    for _ in range(400):
        obs = w.step(wheels, grip, sub)
        if not w.pkg_alive[0]:
            break
        assert math.dist(w.pkg_pos[0], c.decomp_center) >= c.decomp_radius
    assert not w.pkg_alive[0] and w.packages_unpacked == 1
    last = w.pkg_pos[0]
    assert math.dist(last, c.decomp_center) < c.decomp_radius
    born = np.flatnonzero(w.res_state == ob.FREE)
    assert len(born) == 7
    assert np.allclose(np.hypot(*(w.res_pos[born] - last).T), c.unpack_ring_radius)
    # already visible to the pushers' cameras in that step, and as physical bodies in the space
    assert obs[0, ob.N_RESOURCES] == pytest.approx(math.tanh(7))
    assert len(w.space.bodies) == 3 * 2 + 7
    result = w.result()
    assert result.packages_unpacked == 1
    assert result.sum_d_rp == pytest.approx(math.dist((44.9, 20.0), c.decomp_center) - c.decomp_radius)
    assert result.r_decomposition == 0  # R = M − t: nothing left when the episode ends at t
    for _ in range(10):
        w.step(wheels, grip, sub)
    assert w.result().r_decomposition == 10


def test_held_resource_counts_once_when_it_enters_the_nest():
    robots = [(14.0, 20.0, math.pi)]
    w, _ = small_world(robots, resources=[(13.6, 20.0)])
    wheels, grip, sub = idle(1)
    grip[:] = True
    wheels[:] = 5.0
    counts = []
    for _ in range(400):
        w.step(wheels, grip, sub)
        counts.append(w.resources_collected)
        if w.holding[0] < 0 and w.res_state[0] == ob.HELD:
            pytest.fail("a resource is held by nobody")
    assert max(counts) == 1 and counts[-1] == 1
    assert w.res_state[0] == ob.COLLECTED
    r = w.result()
    assert r.resources_collected == 1
    assert r.sum_d_ir == pytest.approx(13.6 - 10.0)  # e(0) − e(T) with e(T) = 0
    assert r.r_transportation > 0  # no single resource left in the world from that step on


def test_pushed_resource_is_collected_once_and_leaves_the_world():
    robots = [(12.0, 20.0, math.pi)]
    w, _ = small_world(robots, resources=[(11.5, 20.0)])
    wheels, grip, sub = idle(1)
    for _ in range(300):
        wheels[:] = steer_to(w, (2.0, 20.0))
        w.step(wheels, grip, sub)
    assert w.resources_collected == 1
    assert len(w.space.bodies) == 2  # the robot and its control body: the resource's body is gone


def test_gripper_takes_only_within_reach_and_angle_and_drops_where_held():
    robots = [(20.0, 20.0, 0.0)]
    w, _ = small_world(robots, resources=[(20.4, 20.2), (19.6, 20.0), (20.15, 20.4)])
    wheels, grip, sub = idle(1)
    grip[:] = True
    w.step(wheels, grip, sub)
    # 0.45 m away at 27°: taken; the one behind (0.4 m at 180°) and the one 0.43 m away at 69° are not
    assert w.holding[0] == 0 and w.res_state[1] == w.res_state[2] == ob.FREE
    held_at = w.res_pos[0].copy()
    assert math.dist(held_at, (20.4, 20.0)) < 1e-6
    # in Chipmunk (the step set it through cpShapeSetFilter): a ghost, its body left in the space
    shape = w._resources[0].shape
    assert shape.filter == space_builder.GHOST and shape.body in w.space.bodies
    assert w._resources[1].shape.filter == space_builder.SOLID
    for _ in range(3):
        w.step(wheels, grip, sub)
    held_at = w.res_pos[0].copy()
    grip[:] = False
    w.step(wheels, grip, sub)
    assert w.holding[0] == -1 and w.res_state[0] == ob.FREE
    assert math.dist(w.res_pos[0], held_at) < 0.05
    # its body put where it was held (cpBodySetPosition), solid again, with the velocity its ghost had
    # (at rest here: taken from rest, and nothing touches a ghost)
    assert shape.filter == space_builder.SOLID
    assert math.dist(shape.body.position, w.res_pos[0]) < 0.05
    assert shape.body.velocity.length < 0.05 and abs(shape.body.angular_velocity) < 0.5


def test_collisions_count_begins_once_per_contact():
    robots = [(20.0, 20.0, 0.0), (21.0, 20.0, math.pi)]
    w, _ = small_world(robots)
    wheels, grip, sub = idle(2)
    wheels[:] = 2.0
    for _ in range(100):
        w.step(wheels, grip, sub)  # they meet and keep pushing each other
    assert w.result().collisions == 1


def test_coverage_and_subtask_steps():
    robots = [(35.0, 20.0, 0.0), (5.0, 20.0, 0.0)]
    w, _ = small_world(robots)
    wheels, grip, sub = idle(2)
    sub[:] = [ob.DECOMPOSITION, ob.TRANSPORTATION]
    for _ in range(50):
        w.step(wheels, grip, sub)
    r = w.result()
    # One robot in mid-field sees a disc of radius 8 (201 m² of the 2000 m² field): about 10 of 100 samples.
    assert 6.0 < r.coverage < 14.0
    assert (r.steps_exploration, r.steps_decomposition, r.steps_transportation) == (0, 50, 50)
