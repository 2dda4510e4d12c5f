"""Every array a world step touches, as one compiled struct: the step kernel takes one argument, not forty.

Handing a compiled function an array costs about 0.1 µs, for each array on each call; a struct costs the
same as one array. The struct holds the very memory of ``World``'s numpy arrays (no copies), so the Python
side keeps reading and writing them as before. It holds them borrowed (``worker.sim.borrowed``), so reading
a field costs no atomic reference count, and ``World`` keeps the owners. The body I/O part (Chipmunk's
addresses) changes whenever bodies enter or leave the space, and the struct is made anew then, with the new
owners.
"""

from __future__ import annotations

from numba import types
from numba.experimental import structref

from worker.jit import kernel
from worker.sim.borrowed import borrowed
from worker.sim.sensors import STEP_SCRATCH

_F1 = types.float64[::1]
_F2 = types.float64[:, ::1]
_I1 = types.int64[::1]
_I4 = types.int32[::1]
_F3 = types.float64[:, :, ::1]

FIELDS = (
    # the world's state (World's own arrays)
    ("robot_pos", _F2),
    ("robot_angle", _F1),
    ("holding", _I1),
    ("res_pos", _F2),
    ("res_state", types.int8[::1]),
    ("res_e0", _F1),
    ("pkg_pos", _F2),
    ("pkg_angle", _F1),
    ("pkg_alive", types.boolean[::1]),
    ("subtask_steps", _I1),
    ("obs", _F2),
    # constants: the world's scalars (kernels.K_*), the sensors' geometry, the bollards, the robots' body ids
    ("k", _F1),
    ("geo", _F1),
    ("bollard_y", _F1),
    ("robot_ids", _I1),
    # what a step hands back: slots whose shapes change, running totals (kernels.T_*), event counts (E_*)
    ("taken", _I1),
    ("dropped", _I1),
    ("collected", _I1),
    ("unpacked", _I1),
    ("totals", _I1),
    ("events", _I1),
    # body I/O (batch_io.BodyIO): the control bodies' velocities to write (a row per robot) and their
    # addresses; then World's addresses of the robots' bodies, of each resource slot's body and shape and of
    # each package's body (0: none in the space), and the shape filters a grip sets (ghost, then solid, each
    # as native.shape_filter_words)
    ("vel", _F2),
    ("control_bodies", _I1),
    ("robot_bodies", _I1),
    ("res_bodies", _I1),
    ("res_shapes", _I1),
    ("pkg_bodies", _I1),
    ("grip_filters", _I1),
    # Chipmunk's addresses (batch_io.N_*), and views of the batch arrays' headers (num, max)
    ("native", _I1),
    ("arbiter_header", _I4),
    ("arbiter_words", _I1),
    # the conditions of SPEC §10: which robots have failed, and the noise of the current chunk of steps,
    # a row per step (as the coverage samples), each σ-scaled: on the sensed inputs (kernels.NOISY_COLUMNS)
    # and on the wheels; no rows when that noise is off
    ("failed", types.boolean[::1]),
    ("obs_noise", _F3),
    ("wheel_noise", _F3),
    # what the kernels compute and keep between calls (sensors.StepScratch)
    ("scratch", STEP_SCRATCH),
)


@structref.register
class WorldArraysType(types.StructRef):
    pass


class WorldArrays(structref.StructRefProxy):
    """The Python handle of the struct; made by ``new_world_arrays``, read only by kernels."""


WORLD_ARRAYS = WorldArraysType(FIELDS)


@kernel
def new_world_arrays(
    robot_pos,
    robot_angle,
    holding,
    res_pos,
    res_state,
    res_e0,
    pkg_pos,
    pkg_angle,
    pkg_alive,
    subtask_steps,
    obs,
    k,
    geo,
    bollard_y,
    robot_ids,
    taken,
    dropped,
    collected,
    unpacked,
    totals,
    events,
    vel,
    control_bodies,
    robot_bodies,
    res_bodies,
    res_shapes,
    pkg_bodies,
    grip_filters,
    native,
    arbiter_header,
    arbiter_words,
    failed,
    obs_noise,
    wheel_noise,
    scratch,
):
    # Written out field by field: a generated constructor could not be cached on disk.
    st = structref.new(WORLD_ARRAYS)
    st.robot_pos = borrowed(robot_pos)
    st.robot_angle = borrowed(robot_angle)
    st.holding = borrowed(holding)
    st.res_pos = borrowed(res_pos)
    st.res_state = borrowed(res_state)
    st.res_e0 = borrowed(res_e0)
    st.pkg_pos = borrowed(pkg_pos)
    st.pkg_angle = borrowed(pkg_angle)
    st.pkg_alive = borrowed(pkg_alive)
    st.subtask_steps = borrowed(subtask_steps)
    st.obs = borrowed(obs)
    st.k = borrowed(k)
    st.geo = borrowed(geo)
    st.bollard_y = borrowed(bollard_y)
    st.robot_ids = borrowed(robot_ids)
    st.taken = borrowed(taken)
    st.dropped = borrowed(dropped)
    st.collected = borrowed(collected)
    st.unpacked = borrowed(unpacked)
    st.totals = borrowed(totals)
    st.events = borrowed(events)
    st.vel = borrowed(vel)
    st.control_bodies = borrowed(control_bodies)
    st.robot_bodies = borrowed(robot_bodies)
    st.res_bodies = borrowed(res_bodies)
    st.res_shapes = borrowed(res_shapes)
    st.pkg_bodies = borrowed(pkg_bodies)
    st.grip_filters = borrowed(grip_filters)
    st.native = borrowed(native)
    st.arbiter_header = borrowed(arbiter_header)
    st.arbiter_words = borrowed(arbiter_words)
    st.failed = borrowed(failed)
    st.obs_noise = borrowed(obs_noise)
    st.wheel_noise = borrowed(wheel_noise)
    st.scratch = scratch
    return st


structref.define_boxing(WorldArraysType, WorldArrays)
