"""All robots' sensors in one compiled pass (SPEC §2): IR rays, omni-camera, global bearings, coverage.

One call per step computes the whole observation matrix. Robot pairs are visited once each (the distance of
a pair is the same from either side, to the bit), and that one visit feeds both robots' cameras and tests
each one's rays against the other. Rays are tested only against shapes that can reach them; every filter
that skips a shape is either the exact one the results were recorded with, or conservative by a margin
far above rounding, so the observation is bit-identical to testing every shape (tests/worker/test_golden.py).
"""

from __future__ import annotations

import math

import numpy as np
from numba import types
from numba.experimental import structref

from worker.fastmath import tanh
from worker.jit import kernel
from worker.sim import grid
from worker.sim import observation as ob
from worker.sim.borrowed import borrowed
from worker.sim.config import WorldConfig
from worker.sim.float_mod import py_mod
from worker.sim.raycast import NO_HIT, ray_arena, ray_box, ray_circle

# Indices into the geometry vector handed to the kernel (one array keeps the call cheap).
G_ROBOT_R, G_RES_R, G_PKG_HALF, G_WIDTH, G_HEIGHT, G_IR_RANGE, G_CAM_RANGE, G_ROBOT_COUNT_SCALE = range(8)
G_NEST_X, G_NEST_Y, G_DEC_X, G_DEC_Y, G_BOL_X, G_BOL_R, G_BOL_SPACING, G_IR_COUNT = range(8, 16)
G_GRID_MIN, G_GRID_CROWD = 16, 17
N_GEOMETRY = 18

# Components of a ray's direction in the scratch's ``rays`` (robot, component, ray): each component's rays
# side by side, so a robot's eight rays are tested against one shape in SIMD lanes. A ray's start and end
# are not kept but computed where used (``_ray_ends``), with the same bits: the array stays a third as
# large, which at 300 robots is 77 KB less written and read each step.
R_UX, R_UY = range(2)
N_RAY = 2

GRID_MIN_ROBOTS = 64
"""From this swarm size on, the camera and IR candidates come from a uniform grid of the robots instead of
every pair: below it, the all-pairs pass (vectorised over the robots) is cheaper than binning them. Both give
the same bits (``tests/worker/sim/test_grid.py``)."""

NEAR_WIDTH = 128
"""Each robot's list of the objects within IR reach holds at most this many (``near``): the memory is n × this,
not n × n (72 MB at 3,000 robots). A robot with more is tested against every object instead, with the same
filter, so the rays see the same objects (``tests/worker/sim/test_grid.py``)."""

CAND_BLOCK = 8
"""The grid's robot pass pads each robot's candidates to a multiple of this (``_robots_by_grid``)."""

GRID_CROWD = 4.0
"""The grid is used only where it leaves fewer than 1 / this of all pairs to compare: a crowd packed into a
few cells is cheaper all-pairs, whose loops run in SIMD lanes, the grid's not (0: always the grid)."""


def geometry_vector(config: WorldConfig) -> np.ndarray:
    g = np.zeros(N_GEOMETRY)
    g[G_ROBOT_R] = config.robot_radius
    g[G_RES_R] = config.resource_radius
    g[G_PKG_HALF] = config.package_side / 2
    g[G_WIDTH] = config.arena_width
    g[G_HEIGHT] = config.arena_height
    g[G_IR_RANGE] = config.ir_range
    g[G_CAM_RANGE] = config.camera_range
    g[G_ROBOT_COUNT_SCALE] = config.robot_count_scale
    g[G_NEST_X], g[G_NEST_Y] = config.nest_center
    g[G_DEC_X], g[G_DEC_Y] = config.decomp_center
    g[G_BOL_X] = config.nest_width
    g[G_BOL_R] = config.bollard_radius
    g[G_BOL_SPACING] = config.bollard_spacing
    g[G_IR_COUNT] = config.ir_count
    g[G_GRID_MIN] = GRID_MIN_ROBOTS
    g[G_GRID_CROWD] = GRID_CROWD
    return g


_F1 = types.float64[::1]
_I1 = types.int64[::1]


@structref.register
class StepScratchType(types.StructRef):
    pass


class StepScratch(structref.StructRefProxy):
    """What the step kernels compute and keep between calls, which nothing outside them reads (``new_step_scratch``)."""


STEP_SCRATCH = StepScratchType(
    (
        ("ray_cos", _F1),
        ("ray_sin", _F1),  # each IR ray's direction relative to the heading
        ("robot_cos", _F1),
        ("robot_sin", _F1),  # of each robot's heading, from the last read until the next
        ("rays", types.float64[:, :, ::1]),
        ("ir", types.float64[:, ::1]),  # sense: each ray (R_*), its first hit so far
        ("xs", _F1),
        ("ys", _F1),
        ("d2", _F1),  # sense: robot positions, one object's squared distances
        ("near", types.int64[:, ::1]),
        ("n_near", _I1),  # sense: objects within IR reach, per robot
        ("count", _I1),
        ("best", _F1),
        ("best_j", _I1),  # sense: the camera's count and nearest, per robot
        ("tanh_count", _F1),
        ("tanh_robots", _F1),  # tanh(k) and tanh(k / robot scale): counts are integers
        ("cell_of", _I1),
        ("cell_start", _I1),
        ("cell_items", _I1),  # sense: the robots' grid (``worker.sim.grid``)
        ("cand", _I1),  # sense: the robots in the nine cells around one object
        ("cell_x", _F1),
        ("cell_y", _F1),  # sense: the robots' positions in the grid's order
        ("cand_x", _F1),
        ("cand_y", _F1),
        ("cand_q", _I1),  # sense: the robots of the nine cells around one cell
        ("cand_bits", _I1),  # sense: their squared distances from one robot, as the floats' bits
        ("res_cell_of", _I1),
        ("res_start", _I1),
        ("res_items", _I1),
        ("res_cand", _I1),  # the gripper's grid
    )
)


@kernel(inline=True)
def grid_frame(g):
    """The grid of the world of geometry ``g``: 1 / cell side, columns, rows. A cell is at least the camera's
    range and every IR reach wide, with a margin far above rounding, so whatever a robot can see or touch
    lies in its own cell or one of the eight around it."""
    rr = g[G_ROBOT_R]
    reach = rr + g[G_IR_RANGE]
    side = max(g[G_CAM_RANGE], reach + max(rr, g[G_RES_R], g[G_PKG_HALF] * math.sqrt(2.0))) + 1e-6
    gw, gh = grid.shape(side, g[G_WIDTH], g[G_HEIGHT])
    return 1.0 / side, gw, gh


@kernel
def new_step_scratch(n, n_res, n_ir, max_count, robot_scale, g, near_width):
    """The scratch of a world of ``n`` robots and ``n_res`` resource slots; ``max_count``: the most objects
    of one kind a camera can count; ``g``: the world's geometry vector, for the grid's size; ``near_width``:
    the length of each robot's list of objects within IR reach. Returns the struct, whose arrays are
    borrowed (``worker.sim.borrowed``), and their owners, to be kept with it."""
    ray_cos = np.empty(n_ir)
    ray_sin = np.empty(n_ir)
    for k in range(n_ir):
        ray_cos[k] = math.cos(k * (2.0 * math.pi / n_ir))
        ray_sin[k] = math.sin(k * (2.0 * math.pi / n_ir))
    # The same tanh, of the same integer (or the same quotient), as computing it for each robot each step.
    tanh_count = np.empty(max_count + 1)
    for k in range(max_count + 1):
        tanh_count[k] = tanh(k)
    tanh_robots = np.empty(max(n, 1))
    for k in range(max(n, 1)):
        tanh_robots[k] = tanh(k / robot_scale)
    _, gw, gh = grid_frame(g)
    robot_cos = np.empty(n)
    robot_sin = np.empty(n)
    rays = np.empty((n, N_RAY, n_ir))
    ir = np.empty((n, n_ir))
    xs = np.empty(n)
    ys = np.empty(n)
    d2 = np.empty(n)
    near = np.empty((n, max(min(n, near_width), 1)), np.int64)
    n_near = np.zeros(n, np.int64)
    count = np.zeros(n, np.int64)
    best = np.empty(n)
    best_j = np.empty(n, np.int64)
    cell_of = np.empty(n, np.int64)
    cell_start = np.zeros(gw * gh + 1, np.int64)
    cell_items = np.empty(n, np.int64)
    cand = np.empty(n, np.int64)
    cell_x = np.empty(n)
    cell_y = np.empty(n)
    cand_x = np.empty(n + CAND_BLOCK)
    cand_y = np.empty(n + CAND_BLOCK)
    cand_bits = np.empty(n + CAND_BLOCK, np.int64)
    cand_q = np.empty(n + CAND_BLOCK, np.int64)
    res_cell_of = np.empty(n_res, np.int64)
    res_start = np.zeros(gw * gh + 1, np.int64)
    res_items = np.empty(n_res, np.int64)
    res_cand = np.empty(n_res, np.int64)
    sc = structref.new(STEP_SCRATCH)
    sc.ray_cos = borrowed(ray_cos)
    sc.ray_sin = borrowed(ray_sin)
    sc.robot_cos = borrowed(robot_cos)
    sc.robot_sin = borrowed(robot_sin)
    sc.rays = borrowed(rays)
    sc.ir = borrowed(ir)
    sc.xs = borrowed(xs)
    sc.ys = borrowed(ys)
    sc.d2 = borrowed(d2)
    sc.near = borrowed(near)
    sc.n_near = borrowed(n_near)
    sc.count = borrowed(count)
    sc.best = borrowed(best)
    sc.best_j = borrowed(best_j)
    sc.tanh_count = borrowed(tanh_count)
    sc.tanh_robots = borrowed(tanh_robots)
    sc.cell_of = borrowed(cell_of)
    sc.cell_start = borrowed(cell_start)
    sc.cell_items = borrowed(cell_items)
    sc.cand = borrowed(cand)
    sc.cell_x = borrowed(cell_x)
    sc.cell_y = borrowed(cell_y)
    sc.cand_x = borrowed(cand_x)
    sc.cand_y = borrowed(cand_y)
    sc.cand_bits = borrowed(cand_bits)
    sc.cand_q = borrowed(cand_q)
    sc.res_cell_of = borrowed(res_cell_of)
    sc.res_start = borrowed(res_start)
    sc.res_items = borrowed(res_items)
    sc.res_cand = borrowed(res_cand)
    owners = (
        ray_cos,
        ray_sin,
        robot_cos,
        robot_sin,
        rays,
        ir,
        xs,
        ys,
        d2,
        near,
        n_near,
        count,
        best,
        best_j,
        tanh_count,
        tanh_robots,
        cell_of,
        cell_start,
        cell_items,
        cand,
        cell_x,
        cell_y,
        cand_x,
        cand_y,
        cand_bits,
        cand_q,
        res_cell_of,
        res_start,
        res_items,
        res_cand,
    )
    return sc, owners


structref.define_boxing(StepScratchType, StepScratch)


def step_scratch(config: WorldConfig, near_width: int = NEAR_WIDTH) -> StepScratch:
    # a camera counts at most every other robot, every resource slot and the held one, or every package
    most = max(config.max_resources + 1, config.n_packages, config.n_robots)
    sc, owners = new_step_scratch(
        config.n_robots,
        config.max_resources,
        config.ir_count,
        most,
        config.robot_count_scale,
        geometry_vector(config),
        near_width,
    )
    sc.owners = owners  # the struct's arrays are borrowed: these keep their memory for as long as it lives
    return sc


MARGIN = 1e-9
"""Slack of the conservative filters, in metres: many orders above the rounding of the exact tests."""


@kernel(inline=True)
def wrap_pi(a):
    """``(a + π) % 2π − π``, Python's float modulo, bit for bit: fmod is slow, and for |a| < 3π one
    conditional add or subtract gives exactly what it gives (beyond, ``py_mod``)."""
    x = a + math.pi
    m = 2.0 * math.pi
    if 0.0 <= x < m:
        r = x
    elif -m <= x < 0.0:
        r = x + m  # Python's modulo adds m to fmod's negative remainder, which is x itself here
    elif m <= x < 2.0 * m:
        r = x - m  # exact (Sterbenz): what fmod returns
    else:
        r = py_mod(x, m)
    return r - math.pi


@kernel(inline=True)
def bearing(dx, dy, heading):
    """Direction of (dx, dy) relative to ``heading``, divided by π, in [−1, 1]."""
    return wrap_pi(math.atan2(dy, dx) - heading) / math.pi


@kernel(inline=True)
def _ray_rows(rays, i):
    """Robot i's rays' directions, a view per component: ux, uy."""
    return rays[i, R_UX], rays[i, R_UY]


@kernel(inline=True)
def _ray_ends(px, py, ux, uy, start, reach):
    """A ray's start and end (ax, ay, bx, by), from its robot's centre (px, py) and its direction: the rays
    start ``start`` and end ``reach`` from the centre."""
    return px + start * ux, py + start * uy, px + reach * ux, py + reach * uy


@kernel(inline=True)
def _ray_hits_disc(ir, i, rays, px, py, start, reach, cx, cy, radius, behind):
    """Robot i's rays (``_ray_ends``: its centre (px, py)) against a disc centred at (cx, cy).

    The filter is the one the recorded results used: a disc farther than its radius from a ray's line, or
    (``behind``: its centre, else its whole extent) before the ray's start, or past its end, is not tested.
    Branch-free, every ray tested and the filter applied to the result, so the rays run in SIMD lanes: a
    branch per ray on where the disc lies is mispredicted about as often as not.

    A ray keeps the least of its hits, and the order of the discs cannot change it: every hit so far and
    every result of ``ray_circle`` is NO_HIT or in [0, 1], never NaN and never −0 (a ray starting on the
    disc is the inside case, +0), so equal values have equal bits.
    """
    ux, uy = _ray_rows(rays, i)
    hit = ir[i]
    dx = cx - px
    dy = cy - py
    for k in range(hit.shape[0]):
        along = dx * ux[k] + dy * uy[k]
        perp = dx * uy[k] - dy * ux[k]
        before = (along < 0.0) if behind else (along + radius < 0.0)
        skip = (abs(perp) > radius) | (along - radius > reach) | before
        ax, ay, bx, by = _ray_ends(px, py, ux[k], uy[k], start, reach)
        tt = ray_circle(ax, ay, bx, by, cx, cy, radius)
        old = hit[k]
        take = (tt < old) & (not skip)
        hit[k] = tt if take else old


@kernel(inline=True)
def _squared_distances(qx, qy, xs, ys, d2):
    """d2[j] = |q − robot j|², with q − robot j as each robot's own scan computed it (element-wise)."""
    for j in range(xs.shape[0]):
        dx = qx - xs[j]
        dy = qy - ys[j]
        d2[j] = dx * dx + dy * dy


@kernel(inline=True)
def _nearest_to_obs(obs, j, dist_col, bearing_col, best, best_j, pos, xs, ys, heading, cam):
    """The camera's distance and bearing of robot j's nearest object of one kind (``pos`` its positions)."""
    q = best_j[j]
    if q >= 0:
        obs[j, dist_col] = math.sqrt(best[j]) / cam
        obs[j, bearing_col] = bearing(pos[q, 0] - xs[j], pos[q, 1] - ys[j], heading)
    else:
        obs[j, dist_col] = 1.0
        obs[j, bearing_col] = 0.0


@kernel(inline=True)
def _camera_update(d2, q, cam2, count, best, best_j):
    """Object q at squared distances ``d2`` from each robot: count it where in range, and make it the
    nearest where it is closer than the nearest so far (or the first in range). Element-wise, branch-free."""
    for j in range(d2.shape[0]):
        d = d2[j]
        old = best[j]
        old_j = best_j[j]
        inside = d <= cam2
        closer = inside & ((d < old) | (old_j < 0))
        # Every store unconditional, as arithmetic: a masked store here would stall the next object's loads
        # of the same robots (no store forwarding). While none is nearest, best is cam2 ≥ d.
        count[j] += np.int64(inside)
        best[j] = min(old, d if inside else np.inf)
        best_j[j] = old_j + (q - old_j) * np.int64(closer)


@kernel(inline=True)
def _see(d, j, q, cam2, count, best, best_j):
    """``_camera_update`` for one robot j: object q at squared distance d."""
    if d <= cam2:
        count[j] += 1
        if d < best[j] or best_j[j] < 0:
            best[j] = d
            best_j[j] = q


@kernel(inline=True)
def _see_around(qx, qy, q, xs, ys, inv, gw, gh, start, items, cand, d2, cam2, count, best, best_j):
    """The grid's ``_squared_distances`` and ``_camera_update``: object q at (qx, qy) against the robots of the
    nine cells around it, which it leaves in ``cand``; returns how many."""
    m = grid.around(qx, qy, inv, gw, gh, start, items, cand)
    for t in range(m):
        j = cand[t]
        dx = qx - xs[j]
        dy = qy - ys[j]
        d2[j] = dx * dx + dy * dy
        _see(d2[j], j, q, cam2, count, best, best_j)
    return m


_INF_BITS = 0x7FF0000000000000
"""The bits of +inf as an int64: above those of every finite non-negative float, below every NaN's."""


@kernel(inline=True)
def _robots_by_grid(
    xs,
    ys,
    cell_of,
    gw,
    gh,
    start,
    items,
    cell_x,
    cell_y,
    cam2,
    lim,
    count,
    best,
    best_j,
    near,
    ir,
    rays,
    rr,
    reach,
    cand_x,
    cand_y,
    cand_bits,
    cand_q,
):
    """The robots' camera and rays over the grid, robot by robot: robot j scans the robots of the nine cells
    around it for its count and nearest, and tests its rays against those within IR reach (``near``, a
    scratch row). The same bits as the all-pairs pass: the nearest is the lowest index among the closest,
    as a scan in index order keeps the first of equals, and a ray's first hit is the least of its hits,
    whatever the order the robots come in (``_ray_hits_disc``).

    The robots go in the grid's order, so those of one cell share one gathering of the nine cells' robots
    (``cand_x``, ``cand_y``, ``cand_q``): a swarm crowds a few cells, and each row of cells gathered is a
    loop of a few iterations whose end is mispredicted. The candidates are padded to whole blocks of
    ``CAND_BLOCK``, so the loops over them have no scalar remainder. Their squared distances are kept as
    the bits of the floats, as int64 (``cand_bits``): for non-negative floats (a sum
    of squares, never −0) and NaN their order is the floats' order, so the count, the nearest and the
    lowest index at it are integer reductions, which run in SIMD lanes where a float compare-and-keep
    would be one long dependency chain from candidate to candidate."""
    n = xs.shape[0]
    cam2_key = np.float64(cam2).view(np.int64)
    lim_key = np.float64(lim).view(np.int64)
    here = -1
    m = 0
    mp = 0
    for s in range(n):
        j = items[s]
        if cell_of[j] != here:
            here = cell_of[j]
            cx = here % gw
            m = 0
            r0, r1 = grid.rows_around(here // gw, gh)
            for row in range(r0, r1):
                lo, hi = grid.row_run(start, gw, row, cx)
                run_x = cell_x[lo:hi]  # views that start at 0: the loops then need no negative-index wrap
                run_y = cell_y[lo:hi]
                run_q = items[lo:hi]
                out_x = cand_x[m : m + hi - lo]
                out_y = cand_y[m : m + hi - lo]
                out_q = cand_q[m : m + hi - lo]
                for t in range(hi - lo):
                    out_x[t] = run_x[t]
                    out_y[t] = run_y[t]
                    out_q[t] = run_q[t]
                m += hi - lo
            # Padded to whole blocks with candidates at infinity (no robot's index, never in range), so
            # the loops below run in SIMD lanes only, without a scalar remainder of unpredictable length.
            mp = -(-m // CAND_BLOCK) * CAND_BLOCK
            for t in range(m, mp):
                cand_x[t] = np.inf
                cand_y[t] = np.inf
                cand_q[t] = n
        xj = xs[j]
        yj = ys[j]
        at_x = cand_x[:mp]
        at_y = cand_y[:mp]
        keys = cand_bits[:mp]
        qs = cand_q[:mp]
        seen = 0
        kmin = _INF_BITS
        for t in range(mp):
            dx = at_x[t] - xj
            dy = at_y[t] - yj
            key = np.float64(dx * dx + dy * dy).view(np.int64)
            keys[t] = key
            inside = (key <= cam2_key) & (qs[t] != j)
            seen += np.int64(inside)
            kmin = min(kmin, key if inside else _INF_BITS)
        bq = n  # none: an index above every robot's
        for t in range(mp):
            bq = min(bq, qs[t] if (keys[t] == kmin) & (qs[t] != j) else n)
        k = 0
        for t in range(m):  # stored unconditionally, counted branch-free
            near[k] = qs[t]
            k += np.int64((keys[t] < lim_key) & (qs[t] != j))
        for c in range(k):
            q = near[c]
            _ray_hits_disc(ir, j, rays, xj, yj, rr, reach, xs[q], ys[q], rr, True)
        count[j] = seen
        if kmin < _INF_BITS:
            best[j] = np.int64(kmin).view(np.float64)
            best_j[j] = bq
        else:
            best[j] = cam2
            best_j[j] = -1


@kernel(inline=True)
def _may_reach(dx, dy, ux, uy, bound, start, reach):
    """Conservative: False only if a shape within ``bound`` of (dx, dy) cannot touch the ray at all."""
    perp = dx * uy - dy * ux
    if abs(perp) > bound + MARGIN:
        return False
    along = dx * ux + dy * uy
    return along + bound >= start - MARGIN and along - bound <= reach + MARGIN


@kernel
def sense(robot_pos, robot_angle, holding, res_pos, res_state, pkg_pos, pkg_angle, pkg_alive, bollard_y, g, obs, sc):
    """Fill ``obs`` (n_robots × N_OBS) from the current state; ``sc``: the step's scratch, whose robot_cos
    and robot_sin hold the headings' cosines and sines. Returns nothing."""
    _sense(
        (robot_pos, robot_angle, holding, res_pos, res_state, pkg_pos, pkg_angle, pkg_alive, bollard_y),
        g,
        obs,
        (sc.ray_cos, sc.ray_sin, sc.robot_cos, sc.robot_sin, sc.rays, sc.ir),
        (sc.xs, sc.ys, sc.d2, sc.near, sc.n_near),
        (sc.count, sc.best, sc.best_j, sc.tanh_count, sc.tanh_robots),
        (sc.cell_of, sc.cell_start, sc.cell_items, sc.cand, sc.cell_x, sc.cell_y),
        (sc.cand_x, sc.cand_y, sc.cand_bits, sc.cand_q),
    )


# Without reference counting: every array here is borrowed from the caller for the call, and the per-robot
# helpers' array arguments otherwise cost an atomic increment and decrement each (about 4 µs a step at 30 robots).
# The arrays come in groups: the world's (``world``: robots, resources, packages, bollards), the rays'
# (``beams``: directions, each ray's unit vector and first hit), the scan's (``scan``: positions, one
# object's squared distances, the objects within IR reach), the camera's (``camera``: counts and nearest,
# and the tanh tables of counts) and the robots' grid (``cells``, ``pairs``). Each pass is inlined here.
@kernel(nrt=False)
def _sense(world, g, obs, beams, scan, camera, cells, pairs):
    _walls(world, g, beams)
    by_grid = _robots(world, g, obs, beams, scan, camera, cells, pairs)
    _resources(world, g, obs, beams, scan, camera, cells, by_grid)
    _packages(world, g, obs, beams, scan, camera, cells, by_grid)
    _own(world, g, obs, beams)


@kernel(inline=True)
def _reach(g):
    """How far from a robot's centre its rays end."""
    return g[G_ROBOT_R] + g[G_IR_RANGE]


@kernel(inline=True)
def _walls(world, g, beams):
    """Each robot's rays' directions (relative to the heading, rotated with two products instead of cos/sin;
    a ray starts on the robot's surface and ends ``reach`` from its centre), and each ray's first hit so
    far, starting with the walls."""
    robot_pos = world[0]
    ray_c, ray_s, robot_cos, robot_sin, rays, ir = beams
    n = robot_pos.shape[0]
    rr = g[G_ROBOT_R]
    width = g[G_WIDTH]
    height = g[G_HEIGHT]
    n_ir = int(g[G_IR_COUNT])
    reach = _reach(g)
    dir_c = (ray_c[0], ray_c[1], ray_c[2], ray_c[3], ray_c[4], ray_c[5], ray_c[6], ray_c[7])  # ob.N_IR rays
    dir_s = (ray_s[0], ray_s[1], ray_s[2], ray_s[3], ray_s[4], ray_s[5], ray_s[6], ray_s[7])
    # A ray whose start is in the open arena and whose end lies more than 1e-6 inside every wall cannot
    # reach a wall: each wall's t would exceed 1 by far more than rounding. A robot farther than its rays'
    # reach (and the margin) from every wall has only such rays, which saves most robots the walls.
    edge = reach + 1e-6 + MARGIN
    for i in range(n):
        px = robot_pos[i, 0]
        py = robot_pos[i, 1]
        cth = robot_cos[i]
        sth = robot_sin[i]
        ux, uy = _ray_rows(rays, i)
        hit = ir[i]
        for k in range(ob.N_IR):  # directions from the tuples: no store can change them, so the rays vectorise
            ux[k] = cth * dir_c[k] - sth * dir_s[k]
            uy[k] = sth * dir_c[k] + cth * dir_s[k]
        if edge < px < width - edge and edge < py < height - edge:
            for k in range(n_ir):
                hit[k] = NO_HIT
            continue
        for k in range(n_ir):
            ax, ay, bx, by = _ray_ends(px, py, ux[k], uy[k], rr, reach)
            if 0.0 < ax < width and 0.0 < ay < height and 1e-6 < bx < width - 1e-6 and 1e-6 < by < height - 1e-6:
                hit[k] = NO_HIT
            else:
                hit[k] = ray_arena(ax, ay, bx, by, width, height)


@kernel(inline=True)
def _reset_camera(camera, cam2):
    """No object seen yet: every robot's count 0, its nearest none (at the camera's range)."""
    count, best, best_j, _, _ = camera
    count[:] = 0
    best[:] = cam2
    best_j[:] = -1


@kernel(inline=True)
def _robots(world, g, obs, beams, scan, camera, cells, pairs):
    """The camera as passes over one object at a time, updating every robot's count and nearest at once:
    an element-wise loop over the robots, so it vectorises. Objects arrive at each robot in increasing
    index order, as in a per-robot scan, so the nearest keeps the same tie-break (the first of equals).
    Objects within IR reach are kept in a short list per robot for the rays. This pass: the robots, which
    also bins a large swarm into the grid the other passes use (returns whether it did)."""
    robot_pos = world[0]
    robot_angle = world[1]
    _, _, _, _, rays, ir = beams
    xs, ys, d2, near, n_near = scan
    count, best, best_j, _, tanh_robots = camera
    cell_of, cell_start, cell_items, cand, cell_x, cell_y = cells
    cand_x, cand_y, cand_bits, cand_q = pairs
    n = robot_pos.shape[0]
    rr = g[G_ROBOT_R]
    cam = g[G_CAM_RANGE]
    cam2 = cam * cam
    reach = _reach(g)
    for j in range(n):
        xs[j] = robot_pos[j, 0]
        ys[j] = robot_pos[j, 1]
    # near: per robot, the objects within IR reach, ``cap`` of them at most (``NEAR_WIDTH``)
    cap = near.shape[1]
    n_near[:] = 0

    _reset_camera(camera, cam2)
    lim = (reach + rr) * (reach + rr)
    # A large swarm is binned into a grid, and each object is compared with the robots of the nine cells
    # around it only. Resources and packages still come in increasing index order, and the robots' pass
    # takes the lowest index among the closest, so every count, nearest and list is the all-pairs pass's.
    inv, gw, gh = grid_frame(g)
    by_grid = False
    if n >= g[G_GRID_MIN]:
        for j in range(n):
            cell_of[j] = grid.index(xs[j], ys[j], inv, gw, gh)
        grid.sort_into_cells(cell_of, cell_start, cell_items)
        for t in range(n):  # positions in the grid's order, so each row of three cells is one contiguous run
            cell_x[t] = xs[cell_items[t]]
            cell_y[t] = ys[cell_items[t]]
        by_grid = g[G_GRID_CROWD] * grid.pairs_around(cell_of, gw, gh, cell_start, cell_items) < n * n
    if by_grid:
        _robots_by_grid(
            xs,
            ys,
            cell_of,
            gw,
            gh,
            cell_start,
            cell_items,
            cell_x,
            cell_y,
            cam2,
            lim,
            count,
            best,
            best_j,
            cand,
            ir,
            rays,
            rr,
            reach,
            cand_x,
            cand_y,
            cand_bits,
            cand_q,
        )
    else:
        for q in range(n):  # robot q as the object every other robot j sees
            _squared_distances(xs[q], ys[q], xs, ys, d2)
            d2[q] = np.inf  # not itself
            _camera_update(d2, q, cam2, count, best, best_j)
            # The robots within reach of q, in index order: by symmetry (|q − j|² has the same bits as |j − q|²)
            # the same list as collecting q for each such j. Counted branch-free.
            m = 0
            for j in range(n):
                if m < cap:  # a full list only counts (its robot is then tested by a scan): rare, so predicted
                    near[q, m] = j
                m += 1 if d2[j] < lim else 0
            n_near[q] = m
    for j in range(n):
        if not by_grid and n_near[j] > cap:  # more robots within reach than the list holds: scan
            for q in range(n):
                dx = xs[j] - xs[q]  # as the pass that made j's list (j the object) computed it
                dy = ys[j] - ys[q]
                if q != j and dx * dx + dy * dy < lim:
                    _ray_hits_disc(ir, j, rays, xs[j], ys[j], rr, reach, xs[q], ys[q], rr, True)
        else:
            for c in range(0 if by_grid else n_near[j]):  # the grid's pass has tested its rays already
                q = near[j, c]
                _ray_hits_disc(ir, j, rays, xs[j], ys[j], rr, reach, xs[q], ys[q], rr, True)
        _nearest_to_obs(obs, j, ob.ROBOT_DIST, ob.ROBOT_BEARING, best, best_j, robot_pos, xs, ys, robot_angle[j], cam)
        obs[j, ob.N_ROBOTS] = tanh_robots[count[j]]  # tanh(count / robot_scale)
    return by_grid


@kernel(inline=True)
def _see_object(qx, qy, q, by_grid, g, scan, camera, cells):
    """Object q at (qx, qy) in every robot's camera: the robots of the nine cells around it (``cand``) on
    the grid, else all of them. Returns how many robots the squared distances ``d2`` were computed for."""
    xs, ys, d2, _, _ = scan
    count, best, best_j, _, _ = camera
    _, cell_start, cell_items, cand, _, _ = cells
    cam = g[G_CAM_RANGE]
    cam2 = cam * cam
    if by_grid:
        inv, gw, gh = grid_frame(g)
        return _see_around(qx, qy, q, xs, ys, inv, gw, gh, cell_start, cell_items, cand, d2, cam2, count, best, best_j)
    _squared_distances(qx, qy, xs, ys, d2)
    _camera_update(d2, q, cam2, count, best, best_j)
    return xs.shape[0]


@kernel(inline=True)
def _resources(world, g, obs, beams, scan, camera, cells, by_grid):
    """The free resources: the camera's count (with the held one) and nearest, and each robot's rays
    against the discs within IR reach."""
    robot_angle = world[1]
    holding = world[2]
    res_pos = world[3]
    res_state = world[4]
    _, _, _, _, rays, ir = beams
    xs, ys, d2, near, n_near = scan
    count, best, best_j, tanh_count, _ = camera
    cand = cells[3]
    n = world[0].shape[0]
    n_res = res_pos.shape[0]
    rr = g[G_ROBOT_R]
    res_r = g[G_RES_R]
    cam = g[G_CAM_RANGE]
    cam2 = cam * cam
    reach = _reach(g)
    cap = near.shape[1]
    _reset_camera(camera, cam2)
    n_near[:] = 0
    lim = (reach + res_r) * (reach + res_r)
    for q in range(n_res):
        if res_state[q] != ob.FREE:
            continue
        m = _see_object(res_pos[q, 0], res_pos[q, 1], q, by_grid, g, scan, camera, cells)
        for t in range(m):
            j = cand[t] if by_grid else t
            if d2[j] < lim:
                if n_near[j] < cap:
                    near[j, n_near[j]] = q
                n_near[j] += 1
    for j in range(n):
        if n_near[j] > cap:  # more resources within reach than the list holds: test them all
            for q in range(n_res):
                if res_state[q] == ob.FREE:
                    _ray_hits_disc(ir, j, rays, xs[j], ys[j], rr, reach, res_pos[q, 0], res_pos[q, 1], res_r, False)
        else:
            for c in range(n_near[j]):
                q = near[j, c]
                _ray_hits_disc(ir, j, rays, xs[j], ys[j], rr, reach, res_pos[q, 0], res_pos[q, 1], res_r, False)
        _nearest_to_obs(
            obs, j, ob.RESOURCE_DIST, ob.RESOURCE_BEARING, best, best_j, res_pos, xs, ys, robot_angle[j], cam
        )
        # v2: the held resource rides in front of the camera and is counted (SPEC §2)
        obs[j, ob.N_RESOURCES] = tanh_count[count[j] + (1 if holding[j] >= 0 else 0)]


@kernel(inline=True)
def _packages(world, g, obs, beams, scan, camera, cells, by_grid):
    """The packages: the camera's count and nearest, and each robot's rays against the boxes within IR
    reach (their bounding discs first)."""
    robot_angle = world[1]
    pkg_pos = world[5]
    pkg_angle = world[6]
    pkg_alive = world[7]
    _, _, _, _, rays, ir = beams
    xs, ys, d2, _, _ = scan
    count, best, best_j, tanh_count, _ = camera
    cand = cells[3]
    n = world[0].shape[0]
    n_pkg = pkg_pos.shape[0]
    rr = g[G_ROBOT_R]
    half = g[G_PKG_HALF]
    cam = g[G_CAM_RANGE]
    cam2 = cam * cam
    n_ir = int(g[G_IR_COUNT])
    reach = _reach(g)
    pkg_bound = half * math.sqrt(2.0)
    _reset_camera(camera, cam2)
    for q in range(n_pkg):
        if not pkg_alive[q]:
            continue
        qx = pkg_pos[q, 0]
        qy = pkg_pos[q, 1]
        m = _see_object(qx, qy, q, by_grid, g, scan, camera, cells)
        c = math.cos(pkg_angle[q])
        s = math.sin(pkg_angle[q])
        lim = (reach + pkg_bound) * (reach + pkg_bound)
        for t in range(m):
            j = cand[t] if by_grid else t
            if d2[j] < lim:
                dx = qx - xs[j]
                dy = qy - ys[j]
                for k in range(n_ir):
                    if not _may_reach(dx, dy, rays[j, R_UX, k], rays[j, R_UY, k], pkg_bound, rr, reach):
                        continue
                    ax, ay, bx, by = _ray_ends(xs[j], ys[j], rays[j, R_UX, k], rays[j, R_UY, k], rr, reach)
                    tt = ray_box(ax, ay, bx, by, qx, qy, c, s, half)
                    if tt < ir[j, k]:
                        ir[j, k] = tt
    for j in range(n):
        _nearest_to_obs(obs, j, ob.PACKAGE_DIST, ob.PACKAGE_BEARING, best, best_j, pkg_pos, xs, ys, robot_angle[j], cam)
        obs[j, ob.N_PACKAGES] = tanh_count[count[j]]


@kernel(inline=True)
def _own(world, g, obs, beams):
    """Each robot's own inputs: the nest's and decomposition area's bearings, the gripper, its rays against
    the bollards within reach, and the IR readings of every ray's first hit."""
    robot_pos = world[0]
    robot_angle = world[1]
    holding = world[2]
    bollard_y = world[8]
    _, _, _, _, rays, ir = beams
    n = robot_pos.shape[0]
    n_bol = bollard_y.shape[0]
    rr = g[G_ROBOT_R]
    n_ir = int(g[G_IR_COUNT])
    reach = _reach(g)
    bol_x = g[G_BOL_X]
    bol_r = g[G_BOL_R]
    spacing = g[G_BOL_SPACING]
    for i in range(n):
        px = robot_pos[i, 0]
        py = robot_pos[i, 1]
        th = robot_angle[i]
        obs[i, ob.NEST_BEARING] = bearing(g[G_NEST_X] - px, g[G_NEST_Y] - py, th)
        obs[i, ob.DECOMP_BEARING] = bearing(g[G_DEC_X] - px, g[G_DEC_Y] - py, th)
        obs[i, ob.HOLDING] = 1.0 if holding[i] >= 0 else 0.0

        # Bollards within reach of this robot, as an index range along the barrier.
        if abs(px - bol_x) < reach + bol_r:
            k_lo = max(0, int(math.floor((py - reach - bol_r) / spacing - 0.5)))
            k_hi = min(n_bol - 1, int(math.ceil((py + reach + bol_r) / spacing - 0.5)))
            for kb in range(k_lo, k_hi + 1):
                dx = bol_x - px
                dy = bollard_y[kb] - py
                for k in range(n_ir):
                    if not _may_reach(dx, dy, rays[i, R_UX, k], rays[i, R_UY, k], bol_r, rr, reach):
                        continue
                    ax, ay, bx, by = _ray_ends(px, py, rays[i, R_UX, k], rays[i, R_UY, k], rr, reach)
                    tt = ray_circle(ax, ay, bx, by, bol_x, bollard_y[kb], bol_r)
                    if tt < ir[i, k]:
                        ir[i, k] = tt

        for k in range(n_ir):
            t = ir[i, k]
            obs[i, ob.IR0 + k] = t if t < NO_HIT else 1.0


@kernel(inline=True)
def _sees(robot_pos, i, sx, sy, cam2):
    """Whether robot i's camera covers the sample point (sx, sy)."""
    dx = robot_pos[i, 0] - sx
    dy = robot_pos[i, 1] - sy
    return dx * dx + dy * dy <= cam2


@kernel
def coverage(robot_pos, samples, cam):
    """P_s (SPEC §5): how many sample points lie within camera range of at least one robot.

    A sample farther than the camera's range (plus a margin) outside the box around all robots is
    uncovered without looking at each robot; the rest are tested against every robot, as before.
    """
    cam2 = cam * cam
    n = robot_pos.shape[0]
    if n == 0:
        return 0
    x_lo = robot_pos[0, 0]
    x_hi = x_lo
    y_lo = robot_pos[0, 1]
    y_hi = y_lo
    for i in range(1, n):
        x_lo = min(x_lo, robot_pos[i, 0])
        x_hi = max(x_hi, robot_pos[i, 0])
        y_lo = min(y_lo, robot_pos[i, 1])
        y_hi = max(y_hi, robot_pos[i, 1])
    pad = cam + MARGIN
    covered = 0
    for s in range(samples.shape[0]):
        sx = samples[s, 0]
        sy = samples[s, 1]
        if sx < x_lo - pad or sx > x_hi + pad or sy < y_lo - pad or sy > y_hi + pad:
            continue
        for i in range(n):
            if _sees(robot_pos, i, sx, sy, cam2):
                covered += 1
                break
    return covered


@kernel(inline=True)
def coverage_by_grid(samples, g, sc):
    """``coverage`` over the robots' grid that the step's ``sense`` built (swarms of ``G_GRID_MIN`` robots
    or more): each sample is tested against the robots of the nine cells around it only, row by row of
    three cells, each a contiguous run of the positions in the grid's order."""
    cam = g[G_CAM_RANGE]
    cam2 = cam * cam
    inv, gw, gh = grid_frame(g)
    start = sc.cell_start  # read once: each field read is a call to the reference count
    cell_x = sc.cell_x
    cell_y = sc.cell_y
    covered = 0
    for s in range(samples.shape[0]):
        sx = samples[s, 0]
        sy = samples[s, 1]
        cx = grid.cell(sx, inv, gw)
        r0, r1 = grid.rows_around(grid.cell(sy, inv, gh), gh)
        seen = False
        for row in range(r0, r1):
            lo, hi = grid.row_run(start, gw, row, cx)
            for t in range(lo, hi):
                dx = cell_x[t] - sx  # robot − sample, as ``_sees``
                dy = cell_y[t] - sy
                if dx * dx + dy * dy <= cam2:
                    seen = True
                    break
            if seen:
                break
        covered += 1 if seen else 0
    return covered
