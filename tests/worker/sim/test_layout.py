import math

import numpy as np

from worker.seeding import generator
from worker.sim.config import WorldConfig
from worker.sim.layout import sample_layout


def test_layouts_obey_every_placement_rule():
    c = WorldConfig()
    for seed in range(25):
        lay = sample_layout(c, generator(seed))
        dc = np.asarray(c.decomp_center)
        r, p = lay.resource_pos, lay.package_pos
        assert np.all((r[:, 0] >= 12) & (r[:, 0] <= 58) & (r[:, 1] >= 1) & (r[:, 1] <= 39))
        assert np.all((p[:, 0] >= 14) & (p[:, 0] <= 56) & (p[:, 1] >= 3) & (p[:, 1] <= 37))
        assert np.all(np.hypot(*(r - dc).T) > c.decomp_radius)
        assert np.all(np.hypot(*(p - dc).T) >= c.decomp_radius + 2.0 + c.package_bound)
        for i in range(len(p)):
            for j in range(i):
                assert math.dist(p[i], p[j]) >= 2 * c.package_bound + c.package_gap
            for q in r:
                assert math.dist(p[i], q) >= c.package_bound + c.resource_radius + c.object_gap
        for i in range(len(r)):
            for j in range(i):
                assert math.dist(r[i], r[j]) >= 2 * c.resource_radius + c.object_gap
        rob = lay.robot_pos
        assert np.all((rob[:, 0] > c.robot_radius) & (rob[:, 0] < c.nest_width - c.robot_radius))
        d = np.hypot(rob[:, None, 0] - rob[None, :, 0], rob[:, None, 1] - rob[None, :, 1])
        assert np.all(d[np.triu_indices(len(rob), 1)] >= 2 * c.robot_radius)


def test_same_seed_same_layout_and_different_seeds_differ():
    c = WorldConfig()
    a, b, other = (sample_layout(c, generator(s)) for s in (7, 7, 8))
    assert np.array_equal(a.resource_pos, b.resource_pos) and np.array_equal(a.robot_angle, b.robot_angle)
    assert not np.array_equal(a.resource_pos, other.resource_pos)
    assert not np.array_equal(a.package_pos, other.package_pos)
