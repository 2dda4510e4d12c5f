"""Compiled per-step work around the physics step: gripper and drive before it; read-back, events,
coverage and sensors after it.

Each side is one call, since handing a dozen arrays to a compiled function costs microseconds; the
Python side only creates or removes pymunk bodies when something was collected or unpacked.
"""

from __future__ import annotations

import math

import numpy as np

from worker.jit import kernel
from worker.sim import observation as ob
from worker.sim.sensors import coverage, sense

REC_ANGLE, REC_X, REC_Y, REC_VX, REC_VY, REC_W = range(6)

# Scalars of the world handed to the kernels in one vector.
K_GRIP_D, K_GRIP_HALF, K_HOLD, K_VMAX, K_WHEEL_BASE, K_NEST_X, K_DEC_X, K_DEC_Y, K_DEC_R = range(9)
K_RING_R, K_PER_PACKAGE, K_N_RES0, K_CAM = range(9, 13)
N_SCALARS = 13


@kernel
def before_step(robot_pos, robot_angle, holding, gripper, wheels, res_pos, res_state, k,
                ctrl_rec, vel, taken, dropped):
    """Gripper commands, robots in index order, then the drive velocities of the control bodies.

    The gripper takes the nearest free resource within reach and angle (SPEC §2); ``taken``/``dropped``
    receive the slots whose shapes must be hidden/restored. Returns the two counts.
    """
    n_taken = 0
    n_dropped = 0
    g2 = k[K_GRIP_D] * k[K_GRIP_D]
    half = k[K_GRIP_HALF]
    hold = k[K_HOLD]
    vmax = k[K_VMAX]
    base = k[K_WHEEL_BASE]
    for i in range(robot_pos.shape[0]):
        px = robot_pos[i, 0]
        py = robot_pos[i, 1]
        th = robot_angle[i]
        cth = math.cos(th)
        sth = math.sin(th)
        if gripper[i]:
            if holding[i] < 0:
                best = g2
                best_s = -1
                for s in range(res_pos.shape[0]):
                    if res_state[s] != ob.FREE:
                        continue
                    dx = res_pos[s, 0] - px
                    dy = res_pos[s, 1] - py
                    d2 = dx * dx + dy * dy
                    if d2 <= best:
                        rel = math.atan2(dy, dx) - th
                        rel = (rel + math.pi) % (2.0 * math.pi) - math.pi
                        if abs(rel) <= half and (best_s < 0 or d2 < best):
                            best = d2
                            best_s = s
                if best_s >= 0:
                    res_state[best_s] = ob.HELD
                    holding[i] = best_s
                    res_pos[best_s, 0] = px + hold * cth
                    res_pos[best_s, 1] = py + hold * sth
                    taken[n_taken] = best_s
                    n_taken += 1
        elif holding[i] >= 0:
            s = holding[i]
            res_state[s] = ob.FREE
            holding[i] = -1
            dropped[n_dropped] = s
            n_dropped += 1

        left = wheels[i, 0]
        right = wheels[i, 1]
        if not (left == left):  # a NaN command would poison the solver: stand still
            left = 0.0
        if not (right == right):
            right = 0.0
        left = min(max(left, -vmax), vmax)
        right = min(max(right, -vmax), vmax)
        v = 0.5 * (left + right)
        r = ctrl_rec[i]
        vel[r, 0] = v * cth
        vel[r, 1] = v * sth
        vel[r, 2] = (right - left) / base
    return n_taken, n_dropped


@kernel
def after_step(rec, rec_slot, robot_pos, robot_angle, holding, res_pos, res_state, res_e0, pkg_pos,
               pkg_angle, pkg_alive, subtask, subtask_steps, k, collected_free, unpacked, samples,
               bollard_y, geo, obs, vel, arbiters, robot_ids):
    """Everything between one physics step and the next controller call.

    0. the contacts that began in this step and involve a robot (C, SPEC §5), from the arbiters;
    1. scatter the body records into the entity arrays, keeping every velocity for the next write
       (a held resource is a parked ghost: its position is its robot's, not its body's);
    2. held resources follow their robots and count the moment they are inside the nest (SPEC §1);
       free ones inside the nest are collected; a package inside the area is unpacked into a ring of
       resources (their arrays filled here, their bodies made by the caller);
    3. coverage P_s and the observation matrix.
    Returns (held collected, free collected, packages unpacked, P_s, collisions begun).
    """
    collisions = count_robot_begins(arbiters, robot_ids)
    n_robots = robot_pos.shape[0]
    n_res = res_pos.shape[0]
    res0 = 2 * n_robots
    pkg0 = res0 + n_res
    for r in range(rec_slot.shape[0]):
        vel[r, 0] = rec[r, REC_VX]
        vel[r, 1] = rec[r, REC_VY]
        vel[r, 2] = rec[r, REC_W]
        s = rec_slot[r]
        if s < 0:
            continue
        if s < n_robots:
            robot_pos[s, 0] = rec[r, REC_X]
            robot_pos[s, 1] = rec[r, REC_Y]
            robot_angle[s] = rec[r, REC_ANGLE]
        elif s < res0:
            continue
        elif s < pkg0:
            if res_state[s - res0] == ob.FREE:
                res_pos[s - res0, 0] = rec[r, REC_X]
                res_pos[s - res0, 1] = rec[r, REC_Y]
        else:
            pkg_pos[s - pkg0, 0] = rec[r, REC_X]
            pkg_pos[s - pkg0, 1] = rec[r, REC_Y]
            pkg_angle[s - pkg0] = rec[r, REC_ANGLE]

    nest_x = k[K_NEST_X]
    hold = k[K_HOLD]
    n_held = 0
    for i in range(n_robots):
        label = subtask[i]
        if 0 <= label < subtask_steps.shape[0]:
            subtask_steps[label] += 1
        s = holding[i]
        if s >= 0:
            th = robot_angle[i]
            res_pos[s, 0] = robot_pos[i, 0] + hold * math.cos(th)
            res_pos[s, 1] = robot_pos[i, 1] + hold * math.sin(th)
            if res_pos[s, 0] < nest_x:
                res_state[s] = ob.COLLECTED
                holding[i] = -1
                n_held += 1
    n_free = 0
    for s in range(n_res):
        if res_state[s] == ob.FREE and res_pos[s, 0] < nest_x:
            res_state[s] = ob.COLLECTED
            collected_free[n_free] = s
            n_free += 1
    n_unpack = 0
    r2 = k[K_DEC_R] * k[K_DEC_R]
    per = int(k[K_PER_PACKAGE])
    for j in range(pkg_pos.shape[0]):
        if pkg_alive[j]:
            dx = pkg_pos[j, 0] - k[K_DEC_X]
            dy = pkg_pos[j, 1] - k[K_DEC_Y]
            if dx * dx + dy * dy < r2:
                pkg_alive[j] = False
                unpacked[n_unpack] = j
                n_unpack += 1
                base = int(k[K_N_RES0]) + j * per
                for q in range(per):
                    a = 2.0 * math.pi * q / per
                    x = pkg_pos[j, 0] + k[K_RING_R] * math.cos(a)
                    y = pkg_pos[j, 1] + k[K_RING_R] * math.sin(a)
                    res_pos[base + q, 0] = x
                    res_pos[base + q, 1] = y
                    res_state[base + q] = ob.FREE
                    res_e0[base + q] = max(0.0, x - nest_x)

    ps = coverage(robot_pos, samples, k[K_CAM])
    sense(robot_pos, robot_angle, holding, res_pos, res_state, pkg_pos, pkg_angle, pkg_alive, bollard_y, geo, obs)
    return n_held, n_free, n_unpack, ps, collisions


@kernel(inline=True)
def count_robot_begins(arbiters, robot_ids):
    """Arbiter records (body A id, body B id, first-contact flag): count new contacts involving a robot."""
    count = 0
    n_ids = robot_ids.shape[0]
    for a in range(arbiters.shape[0] // 3):
        if arbiters[3 * a + 2] == 0:
            continue
        ia = arbiters[3 * a]
        ib = arbiters[3 * a + 1]
        q = np.searchsorted(robot_ids, ia)
        is_robot = q < n_ids and robot_ids[q] == ia
        if not is_robot:
            q = np.searchsorted(robot_ids, ib)
            is_robot = q < n_ids and robot_ids[q] == ib
        if is_robot:
            count += 1
    return count
