"""All robots' sensors in one compiled pass (SPEC §2): IR rays, omni-camera, global bearings, coverage.

One call per step computes the whole observation matrix. Each robot first gathers the objects within IR
reach (the same distance pass feeds the camera), so a ray is tested against a handful of shapes, not all.
"""

from __future__ import annotations

import math

import numpy as np
from worker.controllers.fastmath import tanh
from worker.jit import kernel

from worker.sim import observation as ob
from worker.sim.config import WorldConfig
from worker.sim.raycast import NO_HIT, ray_arena, ray_box, ray_circle

# Indices into the geometry vector handed to the kernel (one array keeps the call cheap).
G_ROBOT_R, G_RES_R, G_PKG_HALF, G_WIDTH, G_HEIGHT, G_IR_RANGE, G_CAM_RANGE, G_ROBOT_COUNT_SCALE = range(8)
G_NEST_X, G_NEST_Y, G_DEC_X, G_DEC_Y, G_BOL_X, G_BOL_R, G_BOL_SPACING, G_IR_COUNT = range(8, 16)
N_GEOMETRY = 16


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
    return g


@kernel(inline=True)
def bearing(dx, dy, heading):
    """Direction of (dx, dy) relative to ``heading``, divided by π, in [−1, 1]."""
    a = math.atan2(dy, dx) - heading
    a = (a + math.pi) % (2.0 * math.pi) - math.pi
    return a / math.pi


@kernel
def sense(robot_pos, robot_angle, holding, res_pos, res_state, pkg_pos, pkg_angle, pkg_alive,
          bollard_y, g, obs):
    """Fill ``obs`` (n_robots × N_OBS) from the current state. Returns nothing; allocation-free per robot."""
    n = robot_pos.shape[0]
    n_res = res_pos.shape[0]
    n_pkg = pkg_pos.shape[0]
    n_bol = bollard_y.shape[0]
    rr = g[G_ROBOT_R]
    res_r = g[G_RES_R]
    half = g[G_PKG_HALF]
    ir_range = g[G_IR_RANGE]
    cam = g[G_CAM_RANGE]
    cam2 = cam * cam
    robot_scale = g[G_ROBOT_COUNT_SCALE]
    n_ir = int(g[G_IR_COUNT])
    reach = rr + ir_range  # a ray ends this far from the robot's centre
    pkg_bound = half * math.sqrt(2.0)
    bol_x = g[G_BOL_X]
    bol_r = g[G_BOL_R]
    spacing = g[G_BOL_SPACING]

    cand_robot = np.empty(n, np.int64)
    cand_res = np.empty(n_res, np.int64)
    cand_pkg = np.empty(n_pkg, np.int64)
    # Ray directions relative to the heading, rotated per robot with two products instead of cos/sin.
    ray_c = np.empty(n_ir)
    ray_s = np.empty(n_ir)
    for k in range(n_ir):
        ray_c[k] = math.cos(k * (2.0 * math.pi / n_ir))
        ray_s[k] = math.sin(k * (2.0 * math.pi / n_ir))
    pkg_cos = np.empty(n_pkg)
    pkg_sin = np.empty(n_pkg)
    for j in range(n_pkg):
        pkg_cos[j] = math.cos(pkg_angle[j])
        pkg_sin[j] = math.sin(pkg_angle[j])

    for i in range(n):
        px = robot_pos[i, 0]
        py = robot_pos[i, 1]
        th = robot_angle[i]
        cth = math.cos(th)
        sth = math.sin(th)

        # Camera and IR candidates share one distance pass.
        nr = 0
        best = cam2
        best_j = -1
        count = 0
        lim = (reach + rr) * (reach + rr)
        for j in range(n):
            if j == i:
                continue
            dx = robot_pos[j, 0] - px
            dy = robot_pos[j, 1] - py
            d2 = dx * dx + dy * dy
            if d2 < lim:
                cand_robot[nr] = j
                nr += 1
            if d2 <= cam2:
                count += 1
                if d2 < best or best_j < 0:
                    best = d2
                    best_j = j
        if best_j >= 0:
            obs[i, ob.ROBOT_DIST] = math.sqrt(best) / cam
            obs[i, ob.ROBOT_BEARING] = bearing(robot_pos[best_j, 0] - px, robot_pos[best_j, 1] - py, th)
        else:
            obs[i, ob.ROBOT_DIST] = 1.0
            obs[i, ob.ROBOT_BEARING] = 0.0
        obs[i, ob.N_ROBOTS] = tanh(count / robot_scale)

        nres = 0
        best = cam2
        best_j = -1
        count = 0
        lim = (reach + res_r) * (reach + res_r)
        for j in range(n_res):
            if res_state[j] != ob.FREE:
                continue
            dx = res_pos[j, 0] - px
            dy = res_pos[j, 1] - py
            d2 = dx * dx + dy * dy
            if d2 < lim:
                cand_res[nres] = j
                nres += 1
            if d2 <= cam2:
                count += 1
                if d2 < best or best_j < 0:
                    best = d2
                    best_j = j
        if best_j >= 0:
            obs[i, ob.RESOURCE_DIST] = math.sqrt(best) / cam
            obs[i, ob.RESOURCE_BEARING] = bearing(res_pos[best_j, 0] - px, res_pos[best_j, 1] - py, th)
        else:
            obs[i, ob.RESOURCE_DIST] = 1.0
            obs[i, ob.RESOURCE_BEARING] = 0.0
        # v2: the held resource rides in front of the camera and is counted (SPEC §2)
        if holding[i] >= 0:
            count += 1
        obs[i, ob.N_RESOURCES] = tanh(count)

        npk = 0
        best = cam2
        best_j = -1
        count = 0
        lim = (reach + pkg_bound) * (reach + pkg_bound)
        for j in range(n_pkg):
            if not pkg_alive[j]:
                continue
            dx = pkg_pos[j, 0] - px
            dy = pkg_pos[j, 1] - py
            d2 = dx * dx + dy * dy
            if d2 < lim:
                cand_pkg[npk] = j
                npk += 1
            if d2 <= cam2:
                count += 1
                if d2 < best or best_j < 0:
                    best = d2
                    best_j = j
        if best_j >= 0:
            obs[i, ob.PACKAGE_DIST] = math.sqrt(best) / cam
            obs[i, ob.PACKAGE_BEARING] = bearing(pkg_pos[best_j, 0] - px, pkg_pos[best_j, 1] - py, th)
        else:
            obs[i, ob.PACKAGE_DIST] = 1.0
            obs[i, ob.PACKAGE_BEARING] = 0.0
        obs[i, ob.N_PACKAGES] = tanh(count)

        obs[i, ob.NEST_BEARING] = bearing(g[G_NEST_X] - px, g[G_NEST_Y] - py, th)
        obs[i, ob.DECOMP_BEARING] = bearing(g[G_DEC_X] - px, g[G_DEC_Y] - py, th)
        obs[i, ob.HOLDING] = 1.0 if holding[i] >= 0 else 0.0

        # Bollards within reach of this robot, as an index range along the barrier.
        k_lo = 0
        k_hi = -1
        if abs(px - bol_x) < reach + bol_r:
            k_lo = max(0, int(math.floor((py - reach - bol_r) / spacing - 0.5)))
            k_hi = min(n_bol - 1, int(math.ceil((py + reach + bol_r) / spacing - 0.5)))

        for k in range(n_ir):
            ux = cth * ray_c[k] - sth * ray_s[k]
            uy = sth * ray_c[k] + cth * ray_s[k]
            ax = px + rr * ux
            ay = py + rr * uy
            bx = px + reach * ux
            by = py + reach * uy
            t = ray_arena(ax, ay, bx, by, g[G_WIDTH], g[G_HEIGHT])
            # A disc whose centre is farther than its radius from the ray's line, or wholly before or
            # behind the segment, cannot be hit; only the rest go through the exact (Chipmunk) test.
            for c in range(nr):
                j = cand_robot[c]
                dx = robot_pos[j, 0] - px
                dy = robot_pos[j, 1] - py
                along = dx * ux + dy * uy
                perp = dx * uy - dy * ux
                if abs(perp) > rr or along < 0.0 or along - rr > reach:
                    continue
                tt = ray_circle(ax, ay, bx, by, robot_pos[j, 0], robot_pos[j, 1], rr)
                if tt < t:
                    t = tt
            for c in range(nres):
                j = cand_res[c]
                dx = res_pos[j, 0] - px
                dy = res_pos[j, 1] - py
                along = dx * ux + dy * uy
                perp = dx * uy - dy * ux
                if abs(perp) > res_r or along + res_r < 0.0 or along - res_r > reach:
                    continue
                tt = ray_circle(ax, ay, bx, by, res_pos[j, 0], res_pos[j, 1], res_r)
                if tt < t:
                    t = tt
            for c in range(npk):
                j = cand_pkg[c]
                tt = ray_box(ax, ay, bx, by, pkg_pos[j, 0], pkg_pos[j, 1], pkg_cos[j], pkg_sin[j], half)
                if tt < t:
                    t = tt
            for kb in range(k_lo, k_hi + 1):
                tt = ray_circle(ax, ay, bx, by, bol_x, bollard_y[kb], bol_r)
                if tt < t:
                    t = tt
            obs[i, ob.IR0 + k] = t if t < NO_HIT else 1.0


@kernel
def coverage(robot_pos, samples, cam):
    """P_s (SPEC §5): how many sample points lie within camera range of at least one robot."""
    cam2 = cam * cam
    covered = 0
    for s in range(samples.shape[0]):
        sx = samples[s, 0]
        sy = samples[s, 1]
        for i in range(robot_pos.shape[0]):
            dx = robot_pos[i, 0] - sx
            dy = robot_pos[i, 1] - sy
            if dx * dx + dy * dy <= cam2:
                covered += 1
                break
    return covered
