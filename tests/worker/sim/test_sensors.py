"""SPEC §9.4: IR readings equal pymunk's own segment queries; camera outputs equal a brute-force count."""

import math
from collections import Counter

import numpy as np
import pymunk
import pytest

from worker.episode import ScriptedController
from worker.sim import observation as ob
from worker.sim import space_builder
from worker.sim.world import World


def _snapshots(seeds=(0, 1, 2), stops=(0, 150, 400, 900, 1600)):
    """Worlds at moments where robots crowd the nest, the barrier, packages and walls."""
    w = World()
    for seed in seeds:
        ctl = ScriptedController(w, seed)
        obs = w.reset(seed)
        ctl.reset()
        for step in range(max(stops) + 1):
            if step in stops:
                yield w, obs
            obs = w.step(*ctl.act(obs))


def _oracle_ir(world: World, i: int) -> tuple[list[float], list[int]]:
    c = world.config
    p = world.robot_pos[i]
    th = world.robot_angle[i]
    out, kinds = [], []
    for k in range(8):
        u = np.array([math.cos(th + k * math.pi / 4), math.sin(th + k * math.pi / 4)])
        a = p + c.robot_radius * u
        b = p + (c.robot_radius + c.ir_range) * u
        hit = world.space.segment_query_first(tuple(a), tuple(b), 0.0, pymunk.ShapeFilter(group=i + 1))
        if hit is None:
            out.append(c.ir_range)
            kinds.append(0)
        else:
            out.append(hit.alpha * c.ir_range)  # alpha 0: the ray starts inside the shape
            kinds.append(hit.shape.collision_type)
    return out, kinds


def test_ir_matches_segment_query_first_on_thousands_of_rays():
    rays, kinds = 0, Counter()
    worst = 0.0
    for world, obs in _snapshots():
        for i in range(world.config.n_robots):
            expected, hit_kinds = _oracle_ir(world, i)
            got = obs[i, ob.IR0 : ob.IR0 + 8] * world.config.ir_range
            worst = max(worst, float(np.max(np.abs(got - np.array(expected)))))
            rays += 8
            kinds.update(hit_kinds)
    assert rays >= 1000
    assert worst < 1e-6, worst
    # every kind of obstacle was seen, so each code path was checked against the oracle
    for kind in (
        space_builder.ROBOT,
        space_builder.RESOURCE,
        space_builder.PACKAGE,
        space_builder.WALL,
        space_builder.BOLLARD,
        0,
    ):
        assert kinds[kind] > 0, (kind, kinds)


def _bearing(dx, dy, heading):
    a = math.atan2(dy, dx) - heading
    return ((a + math.pi) % (2 * math.pi) - math.pi) / math.pi


def test_camera_and_global_cues_match_brute_force():
    checked = 0
    holders = 0
    for world, obs in _snapshots(seeds=(3,), stops=(0, 300, 1200)):
        c = world.config
        free = world.res_pos[world.res_state == ob.FREE]
        packages = world.pkg_pos[world.pkg_alive]
        for i in range(c.n_robots):
            p, th = world.robot_pos[i], world.robot_angle[i]
            others = np.delete(world.robot_pos, i, axis=0)
            for objs, dist_col, bear_col, count_col in (
                (others, ob.ROBOT_DIST, ob.ROBOT_BEARING, ob.N_ROBOTS),
                (free, ob.RESOURCE_DIST, ob.RESOURCE_BEARING, ob.N_RESOURCES),
                (packages, ob.PACKAGE_DIST, ob.PACKAGE_BEARING, ob.N_PACKAGES),
            ):
                d = [math.dist(p, q) for q in objs]
                in_range = [k for k, v in enumerate(d) if v <= c.camera_range]
                # v2 (SPEC §2): counts squashed by tanh; the resource a robot holds counts in its own camera
                held = int(world.holding[i] >= 0) if count_col == ob.N_RESOURCES else 0
                scale = c.robot_count_scale if count_col == ob.N_ROBOTS else 1.0
                assert obs[i, count_col] == pytest.approx(math.tanh((len(in_range) + held) / scale), abs=1e-13)
                if in_range:
                    k = min(in_range, key=lambda k: d[k])
                    assert obs[i, dist_col] == pytest.approx(d[k] / c.camera_range, abs=1e-12)
                    q = objs[k]
                    assert obs[i, bear_col] == pytest.approx(_bearing(q[0] - p[0], q[1] - p[1], th), abs=1e-12)
                else:
                    assert obs[i, dist_col] == 1.0 and obs[i, bear_col] == 0.0
            nx, ny = c.nest_center
            dx, dy = c.decomp_center
            assert obs[i, ob.NEST_BEARING] == pytest.approx(_bearing(nx - p[0], ny - p[1], th), abs=1e-12)
            assert obs[i, ob.DECOMP_BEARING] == pytest.approx(_bearing(dx - p[0], dy - p[1], th), abs=1e-12)
            assert obs[i, ob.HOLDING] == float(world.holding[i] >= 0)
            holders += int(world.holding[i] >= 0)
            checked += 1
    assert checked == 90
    assert holders > 0  # the held resource's count was checked too


def test_the_observation_indices_match_their_names():
    from worker.sim import observation as ob

    named = {
        "IR0": "ir0",
        "ROBOT_DIST": "robot_dist",
        "ROBOT_BEARING": "robot_bearing",
        "PACKAGE_DIST": "package_dist",
        "PACKAGE_BEARING": "package_bearing",
        "RESOURCE_DIST": "resource_dist",
        "RESOURCE_BEARING": "resource_bearing",
        "NEST_BEARING": "nest_bearing",
        "DECOMP_BEARING": "decomp_bearing",
        "HOLDING": "holding",
        "N_RESOURCES": "n_resources",
        "N_PACKAGES": "n_packages",
        "N_ROBOTS": "n_robots",
    }
    for constant, name in named.items():
        assert getattr(ob, constant) == ob.OBS_INDEX[name], constant
    assert [ob.OBS_INDEX[f"ir{k}"] for k in range(8)] == list(range(ob.IR0, ob.IR0 + 8))
    assert ob.N_OBS == len(ob.OBS_INDEX) == 20
    assert ob.SUBTASK_NAMES[ob.EXPLORATION] == "exploration" and ob.SUBTASK_NAMES[ob.TRANSPORTATION] == "transportation"
