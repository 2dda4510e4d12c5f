"""Compiled per-step work around the physics step: gripper and drive before it; the body writes, Chipmunk's
own step, the contacts and the body reads; then events, coverage and sensors.

A whole step is one call (``step``) with one struct of arrays (``world_arrays``): handing arrays to a
compiled function costs about 0.1 µs each, and a call from Python a few more. Under a compiled
controller, many steps are one call (``worker.episode_loop``), the controller's included. A grip changes
shapes and bodies through Chipmunk's own setters, in the step (``apply_grip``); Python only creates or
removes pymunk bodies, when something was collected or unpacked. The parts are kernels of their own as well, which
``bench sim`` times one by one around pymunk's own ``Space.step``; both ways compute the same bits.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from worker.jit import kernel
from worker.sim import grid
from worker.sim import observation as ob
from worker.sim.batch_io import (
    N_ARBITER_REQ,
    N_EACH_ARBITER,
    N_GET_ANGLE,
    N_GET_ARBITER,
    N_GET_POSITION,
    N_GET_ROTATION,
    N_SET_ANGULAR,
    N_SET_FILTER,
    N_SET_POSITION,
    N_SET_VELOCITY,
    N_SPACE,
    N_STEP,
)
from worker.sim.native import (
    call_ptr_double,
    call_ptr_filter,
    call_ptr_get_double,
    call_ptr_get_vect,
    call_ptr_vect,
    call_space_visit,
    int64_pointer,
)
from worker.sim.sensors import G_GRID_MIN, coverage, coverage_by_grid, grid_frame, sense, wrap_pi

# Scalars of the world handed to the kernels in one vector.
K_GRIP_D, K_GRIP_HALF, K_HOLD, K_VMAX, K_WHEEL_BASE, K_NEST_X, K_DEC_X, K_DEC_Y, K_DEC_R = range(9)
K_RING_R, K_PER_PACKAGE, K_N_RES0, K_CAM = range(9, 13)
N_SCALARS = 13

# Running totals of an episode (WorldArrays.totals) and the event counts of the last step (.events).
T_COLLISIONS, T_COVERED = range(2)
N_TOTALS = 2
E_TAKEN, E_DROPPED, E_HELD, E_FREE, E_UNPACKED = range(5)
N_EVENTS = 5

# The inputs SPEC §10's sensor noise reaches, and each one's lower bound (all reach up to 1): the IR rays,
# the camera's distances (0) and bearings/π (−1), and its counts; not the global bearings or the gripper.
NOISY_COLUMNS = np.array(
    [
        *range(ob.IR0, ob.IR0 + ob.N_IR),
        ob.ROBOT_DIST,
        ob.ROBOT_BEARING,
        ob.PACKAGE_DIST,
        ob.PACKAGE_BEARING,
        ob.RESOURCE_DIST,
        ob.RESOURCE_BEARING,
        ob.N_RESOURCES,
        ob.N_PACKAGES,
        ob.N_ROBOTS,
    ],
    dtype=np.int64,
)
_BEARINGS = (ob.ROBOT_BEARING, ob.PACKAGE_BEARING, ob.RESOURCE_BEARING)
NOISY_LOW = np.array([-1.0 if c in _BEARINGS else 0.0 for c in NOISY_COLUMNS])

# What ``step``/``advance`` return: nothing for Python to do, or collected resources and unpacked packages
# whose bodies Python must remove or make.
QUIET, BODIES = 0, 1


@kernel
def step(st, wheels, gripper, subtask, samples, row, dt):
    """One whole world step; when the gripper took or dropped a resource, its shape and body are changed
    (``apply_grip``) before the physics."""
    if drive(st, wheels, gripper, row):
        apply_grip(st)
    return advance(st, subtask, samples, row, dt)


@kernel
def apply_grip(st):
    """What a grip changes in Chipmunk, straight through its setters: a taken resource's shape becomes a
    ghost that nothing collides with or sees (its body stays in the space: taking it out and back would
    change the space's body order, and with it Chipmunk's results); a dropped one's body is put where it
    was dropped and its shape made solid.

    The dropped body keeps the velocity its ghost had, as it always has: until 2026-12 Python set it at rest
    between a read and a write-back of every body's velocity, and the write-back restored it. Dropping the
    set and the write-back together leaves every body's velocity as it was (a write of the value Chipmunk
    holds changes nothing with sleeping off), so the golden episodes keep their bits."""
    nat = st.native
    set_filter = nat[N_SET_FILTER]
    filters = st.grip_filters
    shapes = st.res_shapes
    bodies = st.res_bodies
    res_pos = st.res_pos
    e = st.events
    taken = st.taken
    for t in range(e[E_TAKEN]):
        call_ptr_filter(set_filter, shapes[taken[t]], filters[0], filters[1])
    dropped = st.dropped
    for t in range(e[E_DROPPED]):
        s = dropped[t]
        call_ptr_vect(nat[N_SET_POSITION], bodies[s], res_pos[s, 0], res_pos[s, 1])
        call_ptr_filter(set_filter, shapes[s], filters[2], filters[3])


@kernel
def advance(st, subtask, samples, row, dt):
    """The rest of a step after the drive and grip: the control bodies' velocities written, Chipmunk's step,
    contacts, poses read, accounting."""
    write_controls(st)
    call_ptr_double(st.native[N_STEP], st.native[N_SPACE], dt)
    collisions = contacts_begun(st)
    read_poses(st)
    return account(st, subtask, samples, row, collisions, True)


@kernel
def step_actions(st, actions, wheels, gripper, subtask, samples, row, dt, carried, rewards):
    """``step`` from an (n, 3) matrix of (left, right, gripper on above 0) rows, the env's actions, with each
    robot's part of ΣD_ir over the step in ``rewards``."""
    read_actions(st, actions, wheels, gripper, carried, rewards)
    what = step(st, wheels, gripper, subtask, samples, row, dt)
    finish_rewards(st, carried, rewards)
    return what


@kernel
def read_actions(st, actions, wheels, gripper, carried, rewards):
    """Wheels and gripper from the action rows; each robot's held resource (``carried``) and its E now
    (``rewards``, which ``finish_rewards`` turns into the decrease)."""
    nest_x = st.k[K_NEST_X]
    holding, res_pos, res_state = st.holding, st.res_pos, st.res_state  # field reads outside the loop
    for i in range(actions.shape[0]):
        wheels[i, 0] = actions[i, 0]
        wheels[i, 1] = actions[i, 1]
        gripper[i] = actions[i, 2] > 0.0
        s = holding[i]
        carried[i] = s
        rewards[i] = _resource_e(res_pos, res_state, s, nest_x) if s >= 0 else 0.0


@kernel
def finish_rewards(st, carried, rewards):
    """Each robot's reward: how much nearer to the nest the resource it held when the step began came
    (all of its E once collected, SPEC §5); zero for a robot that held nothing."""
    nest_x = st.k[K_NEST_X]
    res_pos, res_state = st.res_pos, st.res_state
    for i in range(carried.shape[0]):
        s = carried[i]
        if s >= 0:
            rewards[i] -= _resource_e(res_pos, res_state, s, nest_x)


@kernel(inline=True)
def _resource_e(res_pos, res_state, s, nest_x):
    """E of resource slot ``s`` (SPEC §5): its distance outside the nest, 0 once collected."""
    if res_state[s] == ob.COLLECTED:
        return 0.0
    return max(0.0, res_pos[s, 0] - nest_x)


@kernel
def drive(st, wheels, gripper, row):
    """Gripper and drive (``before_step``), with the wheel noise of the step's ``row``; returns how many
    resources were taken or dropped."""
    e = st.events
    e[E_TAKEN], e[E_DROPPED] = before_step(
        st.robot_pos,
        st.robot_angle,
        st.holding,
        gripper,
        wheels,
        st.res_pos,
        st.res_state,
        st.k,
        st.vel,
        st.taken,
        st.dropped,
        st.geo,
        st.scratch,
        st.failed,
        st.wheel_noise,
        row,
    )
    return e[E_TAKEN] + e[E_DROPPED]


@kernel
def account(st, subtask, samples, row, collisions, count):
    """Events, coverage (sample points ``samples[row]``) and sensors (``after_step``) on the poses just
    read; adds to the totals."""
    e = st.events
    e[E_HELD], e[E_FREE], e[E_UNPACKED], covered = after_step(
        st.robot_pos,
        st.robot_angle,
        st.holding,
        st.res_pos,
        st.res_state,
        st.res_e0,
        st.pkg_pos,
        st.pkg_angle,
        st.pkg_alive,
        subtask,
        st.subtask_steps,
        st.k,
        st.collected,
        st.unpacked,
        samples[row],
        st.bollard_y,
        st.geo,
        st.obs,
        st.robot_bodies,
        st.native[N_GET_ROTATION],
        st.scratch,
    )
    noise = st.obs_noise
    if noise.shape[0] > 0:
        add_sensor_noise(st.obs, noise, row)
    st.totals[T_COLLISIONS] += collisions
    if count:
        st.totals[T_COVERED] += covered
    return BODIES if e[E_HELD] + e[E_FREE] + e[E_UNPACKED] else QUIET


@kernel(inline=True)
def add_sensor_noise(obs, noise, row):
    """SPEC §10's sensor noise: ``noise[row]`` (a column per entry of NOISY_COLUMNS, already × σ) added to
    the sensed inputs, each then clipped to its range."""
    for i in range(obs.shape[0]):
        for q in range(NOISY_COLUMNS.shape[0]):
            col = NOISY_COLUMNS[q]
            obs[i, col] = min(max(obs[i, col] + noise[row, i, q], NOISY_LOW[q]), 1.0)


@kernel
def write_controls(st):
    """The control bodies' velocities from ``vel`` (a row per robot), straight into Chipmunk."""
    nat = st.native
    vel = st.vel
    bodies = st.control_bodies  # read once: a field read is a call to the reference count (a no-op, borrowed)
    for i in range(bodies.shape[0]):
        body = bodies[i]
        call_ptr_vect(nat[N_SET_VELOCITY], body, vel[i, 0], vel[i, 1])
        call_ptr_double(nat[N_SET_ANGULAR], body, vel[i, 2])


@kernel
def read_poses(st):
    """The poses of the robots, the free resources and the packages into the world's arrays, from Chipmunk.
    A held resource is a parked ghost: its position is its robot's, not its body's."""
    nat = st.native
    get_position = nat[N_GET_POSITION]
    get_angle = nat[N_GET_ANGLE]
    robot_pos, robot_angle, robot_bodies = st.robot_pos, st.robot_angle, st.robot_bodies  # each field once
    for i in range(robot_bodies.shape[0]):
        robot_pos[i, 0], robot_pos[i, 1] = call_ptr_get_vect(get_position, robot_bodies[i])
        robot_angle[i] = call_ptr_get_double(get_angle, robot_bodies[i])
    res_pos, res_state, res_bodies = st.res_pos, st.res_state, st.res_bodies
    for s in range(res_bodies.shape[0]):
        if res_state[s] == ob.FREE:
            if res_bodies[s] == 0:
                raise RuntimeError("a free resource has no body in the space")
            res_pos[s, 0], res_pos[s, 1] = call_ptr_get_vect(get_position, res_bodies[s])
    pkg_pos, pkg_angle, pkg_alive, pkg_bodies = st.pkg_pos, st.pkg_angle, st.pkg_alive, st.pkg_bodies
    for j in range(pkg_bodies.shape[0]):
        if pkg_alive[j]:
            if pkg_bodies[j] == 0:
                raise RuntimeError("a package has no body in the space")
            pkg_pos[j, 0], pkg_pos[j, 1] = call_ptr_get_vect(get_position, pkg_bodies[j])
            pkg_angle[j] = call_ptr_get_double(get_angle, pkg_bodies[j])


@kernel
def contacts_begun(st):
    """The contacts that began in the last physics step and involve a robot (C, SPEC §5)."""
    header = st.arbiter_header
    header[0] = 0
    nat = st.native
    call_space_visit(nat[N_EACH_ARBITER], nat[N_SPACE], nat[N_GET_ARBITER], nat[N_ARBITER_REQ])
    if header[0] == 0:
        return 0
    # pymunk grows this array by reallocating it, so its address is read anew each time
    records = numba.carray(int64_pointer(st.arbiter_words[1]), header[0])
    return count_robot_begins(records, st.robot_ids)


@kernel(inline=True)
def _grip_test(s, px, py, th, res_pos, res_state, half, best, best_s):
    """Resource s as robot (px, py, th)'s grip: (best, best_s) updated to the nearest free resource within
    reach and angle, ties to the lower slot, in whatever order the slots come."""
    if res_state[s] != ob.FREE:
        return best, best_s
    dx = res_pos[s, 0] - px
    dy = res_pos[s, 1] - py
    d2 = dx * dx + dy * dy
    if d2 <= best:
        rel = math.atan2(dy, dx) - th
        rel = wrap_pi(rel)  # Python's float modulo to the bit, without fmod's libm call
        if abs(rel) <= half and (best_s < 0 or d2 < best or s < best_s):
            return d2, s
    return best, best_s


@kernel
def before_step(
    robot_pos,
    robot_angle,
    holding,
    gripper,
    wheels,
    res_pos,
    res_state,
    k,
    vel,
    taken,
    dropped,
    geo,
    sc,
    failed,
    wheel_noise,
    row,
):
    """Gripper commands, robots in index order, then the drive velocities of the control bodies.

    The headings' cosines and sines are the ones the last ``after_step`` computed (``sc``, the step's
    scratch): the headings have not changed since.

    The gripper takes the nearest free resource within reach and angle (SPEC §2); ``taken``/``dropped``
    receive the slots whose shapes must be hidden/restored. Returns the two counts. A large swarm looks
    for it among the free resources of the nine grid cells around the robot and those dropped earlier in
    this loop (at the grid's binning they were held), instead of every slot.

    A failed robot's gripper is off and its wheels at 0 (SPEC §10); with wheel noise on, each command is
    × (1 + noise) before the clip.
    """
    n_taken = 0
    n_dropped = 0
    g2 = k[K_GRIP_D] * k[K_GRIP_D]
    half = k[K_GRIP_HALF]
    hold = k[K_HOLD]
    vmax = k[K_VMAX]
    base = k[K_WHEEL_BASE]
    robot_cos = sc.robot_cos  # read once: a field read is a call to the reference count (a no-op, borrowed)
    robot_sin = sc.robot_sin
    res_start = sc.res_start
    res_items = sc.res_items
    res_cand = sc.res_cand
    noisy = wheel_noise.shape[0] > 0
    by_grid = robot_pos.shape[0] >= geo[G_GRID_MIN]
    inv, gw, gh = grid_frame(geo)
    if by_grid:
        res_cell_of = sc.res_cell_of
        for s in range(res_pos.shape[0]):
            free = res_state[s] == ob.FREE
            res_cell_of[s] = grid.index(res_pos[s, 0], res_pos[s, 1], inv, gw, gh) if free else -1
        grid.sort_into_cells(res_cell_of, res_start, res_items)
    for i in range(robot_pos.shape[0]):
        px = robot_pos[i, 0]
        py = robot_pos[i, 1]
        th = robot_angle[i]
        cth = robot_cos[i]
        sth = robot_sin[i]
        if gripper[i] and not failed[i]:
            if holding[i] < 0:
                best = g2
                best_s = -1
                if by_grid:
                    m = grid.around(px, py, inv, gw, gh, res_start, res_items, res_cand)
                    for t in range(m):
                        best, best_s = _grip_test(res_cand[t], px, py, th, res_pos, res_state, half, best, best_s)
                    for t in range(n_dropped):
                        best, best_s = _grip_test(dropped[t], px, py, th, res_pos, res_state, half, best, best_s)
                else:
                    for s in range(res_pos.shape[0]):
                        best, best_s = _grip_test(s, px, py, th, res_pos, res_state, half, best, best_s)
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
        if failed[i]:
            left = 0.0
            right = 0.0
        elif noisy:
            left *= 1.0 + wheel_noise[row, i, 0]
            right *= 1.0 + wheel_noise[row, i, 1]
        left = min(max(left, -vmax), vmax)
        right = min(max(right, -vmax), vmax)
        v = 0.5 * (left + right)
        vel[i, 0] = v * cth
        vel[i, 1] = v * sth
        vel[i, 2] = (right - left) / base
    return n_taken, n_dropped


@kernel
def after_step(
    robot_pos,
    robot_angle,
    holding,
    res_pos,
    res_state,
    res_e0,
    pkg_pos,
    pkg_angle,
    pkg_alive,
    subtask,
    subtask_steps,
    k,
    collected_free,
    unpacked,
    samples,
    bollard_y,
    geo,
    obs,
    robot_bodies,
    get_rotation,
    sc,
):
    """Everything between one physics step (and ``read_poses``) and the next controller call.

    1. the headings' cosines and sines;
    2. held resources follow their robots and count the moment they are inside the nest (SPEC §1);
       free ones inside the nest are collected; a package inside the area is unpacked into a ring of
       resources (their arrays filled here, their bodies made by the caller);
    3. coverage P_s and the observation matrix.
    Returns (held collected, free collected, packages unpacked, P_s).
    """
    n_robots = robot_pos.shape[0]
    n_res = res_pos.shape[0]
    robot_cos = sc.robot_cos  # read once: a field read is a call to the reference count (a no-op, borrowed)
    robot_sin = sc.robot_sin
    for i in range(n_robots):  # once per step, for the sensors, the held resources and the next drive
        # cos and sin of the angle just read, as Chipmunk computed them moving the body: a sincos saved
        robot_cos[i], robot_sin[i] = call_ptr_get_vect(get_rotation, robot_bodies[i])

    nest_x = k[K_NEST_X]
    hold = k[K_HOLD]
    n_held = 0
    for i in range(n_robots):
        label = subtask[i]
        if 0 <= label < subtask_steps.shape[0]:
            subtask_steps[label] += 1
        s = holding[i]
        if s >= 0:
            res_pos[s, 0] = robot_pos[i, 0] + hold * robot_cos[i]
            res_pos[s, 1] = robot_pos[i, 1] + hold * robot_sin[i]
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

    sense(robot_pos, robot_angle, holding, res_pos, res_state, pkg_pos, pkg_angle, pkg_alive, bollard_y, geo, obs, sc)
    if n_robots >= geo[G_GRID_MIN]:  # sense has binned the robots
        ps = coverage_by_grid(samples, geo, sc)
    else:
        ps = coverage(robot_pos, samples, k[K_CAM])
    return n_held, n_free, n_unpack, ps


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
