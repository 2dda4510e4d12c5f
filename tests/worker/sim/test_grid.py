"""The grid that large swarms search their neighbours in changes which objects are compared, never a bit.

Each case runs the same episode twice, once with the grid on for every swarm size and every crowd
(``G_GRID_MIN`` 1, ``G_GRID_CROWD`` 0) and once with it off, and compares every step's observation, poses
and resource states. The scripted policy grips, drops and carries home, so the gripper's grid is checked
where it matters.
"""

import hashlib
import math

import numba
import numpy as np
import pytest

from worker.bench import bench_world
from worker.controllers.artefact import elman_artefact
from worker.controllers.swarm import SingleController
from worker.seeding import generator
from worker.sim import grid, sensors
from worker.sim import observation as ob
from worker.sim.config import WorldConfig
from worker.sim.scripted import ScriptedPolicy
from worker.sim.world import World


def _episode(
    config: WorldConfig, grid_on: bool, seed: int, steps: int, scripted: bool, near_width: int = sensors.NEAR_WIDTH
):
    w = World(config)
    w._geo[sensors.G_GRID_MIN] = 1 if grid_on else 10**9
    w._geo[sensors.G_GRID_CROWD] = 0.0
    if near_width != sensors.NEAR_WIDTH:
        w._scratch = sensors.step_scratch(config, near_width)
        assert w._scratch.owners[9].shape == (config.n_robots, near_width)  # ``near``, which reset takes up
    obs = w.reset(seed)
    if scripted:
        policy = ScriptedPolicy(w, generator(seed, 0))
        act = policy.act
    else:
        genome = generator(seed, 99).uniform(-1.0, 1.0, 883)
        act = SingleController(elman_artefact("single-b", genome, 0.05), config.n_robots).act
    digest, grips = hashlib.sha256(), 0
    for _ in range(steps):
        obs = w.step(*act(obs))
        for a in (obs, w.robot_pos, w.res_pos, w.res_state, w.pkg_pos):
            digest.update(a.tobytes())
        grips += int((w.holding >= 0).sum())
    return digest.hexdigest(), w.result(), grips


@pytest.mark.parametrize(
    "robots, arena, scripted, steps",
    [
        (30, "same", True, 1500),  # the paper world: grips, collections
        (90, "scaled", True, 1200),  # a swarm spread over a tall arena: most cells empty
        (150, "same", False, 400),  # a crowd in the nest: every cell full
    ],
)
def test_the_grid_gives_the_all_pairs_bits(robots, arena, scripted, steps):
    config = bench_world(robots, arena)
    on = _episode(config, True, 4, steps, scripted)
    off = _episode(config, False, 4, steps, scripted)
    assert on[0] == off[0]
    assert on[1] == off[1]
    if scripted:
        assert on[2] > 0 and on[1].resources_collected > 0  # the gripper's path was exercised


def _sorted(points, side, width, height):
    inv = 1.0 / side
    gw, gh = grid.shape(side, width, height)
    cell_of = np.array([grid.cell(y, inv, gh) * gw + grid.cell(x, inv, gw) for x, y in points], np.int64)
    start, items = np.zeros(gw * gh + 1, np.int64), np.empty(len(points), np.int64)
    grid.sort_into_cells(cell_of, start, items)
    return inv, gw, gh, cell_of, start, items


@pytest.mark.parametrize(
    "robots, scripted, steps, width",
    [
        (30, True, 1500, 1),  # the paper world: a robot often has two robots or two resources within reach
        (150, False, 400, 2),  # a crowd in the nest: 17 to 31 robots within reach of each
    ],
)
def test_a_full_list_of_objects_within_reach_gives_way_to_a_scan_with_the_same_bits(robots, scripted, steps, width):
    """Each robot's list of what lies within IR reach holds ``NEAR_WIDTH`` objects, not n; a robot with more
    is tested against every object. Lists of one or two, which overflow all the time, give the bits of
    lists as long as the swarm."""
    config = bench_world(robots, "same")
    short = _episode(config, False, 4, steps, scripted, near_width=width)
    full = _episode(config, False, 4, steps, scripted, near_width=robots)
    assert short[:2] == full[:2]
    assert sensors.step_scratch(bench_world(3000, "scaled")).owners[9].shape == (3000, sensors.NEAR_WIDTH)


def test_every_point_within_a_cell_side_is_in_the_nine_cells_around():
    rng = np.random.default_rng(0)
    side, width, height = 8.000001, 60.0, 40.0
    points = np.column_stack([rng.uniform(-3, width + 3, 500), rng.uniform(-3, height + 3, 500)])
    points[:3] = [np.nan, 0.0], [np.inf, 5.0], [1.0, -np.inf]  # never in range, but binned without error
    inv, gw, gh, cell_of, start, items = _sorted(points, side, width, height)
    assert sorted(items) == list(range(len(points)))
    for c in range(gw * gh):  # each cell in index order
        assert list(items[start[c] : start[c + 1]]) == sorted(items[start[c] : start[c + 1]])
    out = np.empty(len(points), np.int64)
    for x, y in rng.uniform([-2, -2], [width + 2, height + 2], (200, 2)):
        found = set(out[: grid.around(x, y, inv, gw, gh, start, items, out)])
        near = {j for j, (px, py) in enumerate(points) if (px - x) ** 2 + (py - y) ** 2 <= (side - 1e-6) ** 2}
        assert near <= found
    # the work a grid pass would do: the objects around each object's own cell
    assert grid.pairs_around(cell_of, gw, gh, start, items) == sum(
        grid.around(x, y, inv, gw, gh, start, items, out) for x, y in points
    )
    left_out = cell_of.copy()
    left_out[::3] = -1  # not binned: neither counted nor around anything
    grid.sort_into_cells(left_out, start, items)
    assert (
        grid.pairs_around(left_out, gw, gh, start, items)
        == sum(grid.around(x, y, inv, gw, gh, start, items, out) for x, y in points[left_out >= 0])
        > 0
    )


def test_the_scaled_bench_arena_of_30_robots_is_the_paper_world():
    assert bench_world(30, "scaled") == WorldConfig() == bench_world(30, "same")
    wide = bench_world(300, "scaled")
    assert (wide.arena_height, wide.n_resources, wide.n_packages) == (400.0, 100, 50)


@numba.njit
def _set_headings(sc, angle):  # what the step's pose read leaves in the scratch
    for i in range(angle.shape[0]):
        sc.robot_cos[i] = math.cos(angle[i])
        sc.robot_sin[i] = math.sin(angle[i])


def _lattice_observation(grid_on: bool) -> tuple[np.ndarray, np.ndarray]:
    """``sense`` on 72 robots standing on a 5 m lattice, where every interior robot has four nearest robots
    at exactly the same distance, and resources halfway between some of them (ties everywhere)."""
    w = World(bench_world(72, "same"))
    w._geo[sensors.G_GRID_MIN] = 1 if grid_on else 10**9
    w._geo[sensors.G_GRID_CROWD] = 0.0
    xs, ys = np.meshgrid(2.5 + 5.0 * np.arange(12), 2.5 + 5.0 * np.arange(6))
    order = np.random.default_rng(1).permutation(72)  # index order unlike the cells' order
    w.robot_pos[:] = np.column_stack([xs.ravel(), ys.ravel()])[order]
    w.robot_angle[:] = np.linspace(-3.0, 3.0, 72)
    sc = w._scratch
    _set_headings(sc, w.robot_angle)
    w.holding[:] = -1
    w.res_state[:] = ob.UNBORN
    w.res_state[:20] = ob.FREE
    w.res_pos[:20] = w.robot_pos[:20] + [2.5, 0.0]
    w.pkg_alive[:] = False
    sensors.sense(
        w.robot_pos,
        w.robot_angle,
        w.holding,
        w.res_pos,
        w.res_state,
        w.pkg_pos,
        w.pkg_angle,
        w.pkg_alive,
        w._bollard_y,
        w._geo,
        w.obs,
        sc,
    )
    return w.obs.copy(), w.robot_pos.copy()


def test_ties_go_to_the_lowest_index_with_the_grid_as_without():
    on, pos = _lattice_observation(True)
    off, _ = _lattice_observation(False)
    assert on.tobytes() == off.tobytes()
    # an interior robot's nearest robot is at 5 m, in the bearing of its lowest-indexed lattice neighbour
    j = int(np.flatnonzero((np.abs(pos[:, 0] - 27.5) < 1e-9) & (np.abs(pos[:, 1] - 17.5) < 1e-9))[0])
    d = np.hypot(*(pos - pos[j]).T)
    first = int(np.flatnonzero(np.abs(d - 5.0) < 1e-9).min())
    assert on[j, ob.ROBOT_DIST] == 5.0 / WorldConfig().camera_range
    angle = np.arctan2(*(pos[first] - pos[j])[::-1]) - np.linspace(-3.0, 3.0, 72)[j]
    assert on[j, ob.ROBOT_BEARING] == pytest.approx(((angle + np.pi) % (2 * np.pi) - np.pi) / np.pi)
