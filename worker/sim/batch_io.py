"""What the compiled step needs to read and write the bodies of a space: pymunk.batch, and Chipmunk direct.

``BodyIO`` hands the kernels Chipmunk's addresses (``native``, indexed by the ``N_*`` constants): the
space, the functions they call, and pymunk.batch's arbiter request, whose records (one per cached arbiter,
``cpSpaceEachCachedArbiter`` with pymunk's own visitor) say which contacts began; with views of that
array's header (``num``, ``max``). The calls themselves are made by the kernels (``kernels.read_poses``
and the rest).

A step reads the poses of the bodies it needs, the robots, the free resources and the packages, with one
Chipmunk call each (cpBodyGetPosition, cpBodyGetAngle: the values pymunk's visitor packs, without visiting
the control bodies and parked ghosts too), and sets the velocities of the robots' control bodies directly
(cpBodySetVelocity), since nothing else changes a velocity between two steps: a write-back of the values
Chipmunk holds changes nothing, because sleeping is off (it resets the idle timer only). So a grip, too,
writes no velocity but the control bodies' (``kernels.apply_grip``). The robots' headings' cosines and
sines are Chipmunk's own (cpBodyGetRotation), which it computed from the same angle with the same libm
call when it moved the body. A space whose bodies change gets a new BodyIO with the new struct.
"""

from __future__ import annotations

import math

import numpy as np
import pymunk
import pymunk.batch as pb

from worker.sim import native

ARBITER_FIELDS = pb.ArbiterFields.BODY_A_ID | pb.ArbiterFields.BODY_B_ID | pb.ArbiterFields.IS_FIRST_CONTACT
VELOCITY_WIDTH = 3  # vx, vy, angular velocity

# Entries of BodyIO.native.
(
    N_SPACE,
    N_STEP,
    N_EACH_ARBITER,
    N_GET_ARBITER,
    N_ARBITER_REQ,
    N_SET_VELOCITY,
    N_SET_ANGULAR,
    N_GET_ROTATION,
    N_GET_POSITION,
    N_GET_ANGLE,
    N_SET_POSITION,
    N_SET_FILTER,
) = range(12)
N_NATIVE = 12


def _header(array, dtype) -> np.ndarray:
    """A numpy view of a pmFloatArray/pmIntArray header: (num, max) as int32, or its words as int64."""
    size = pb.ffi.sizeof(pb.ffi.typeof(array).item)
    return np.frombuffer(pb.ffi.buffer(array, size), dtype=dtype)


class BodyIO:
    def __init__(self, space: pymunk.Space, control_bodies: list[pymunk.Body]) -> None:
        if space.sleep_time_threshold != math.inf:
            raise RuntimeError("a step writes only the control bodies' velocities, which needs sleeping off")
        self._space_owner = space  # keeps the space's C object alive while its address is in use
        self._controls = control_bodies  # … and the control bodies'
        # a row per control body, in robot order, which the drive fills each step before it is written
        self.velocities = np.zeros((len(control_bodies), VELOCITY_WIDTH))
        self._arbiter_buf = pb.Buffer()
        self._arbiter_req = self._request(ARBITER_FIELDS, self._arbiter_buf)
        self.arbiter_header = _header(self._arbiter_buf._int_arr, np.int32)
        self.arbiter_words = _header(self._arbiter_buf._int_arr, np.int64)  # word 1: the storage's address
        self.control_addresses = np.array([native.address(b._body) for b in control_bodies], dtype=np.int64)
        fn = native.chipmunk_function
        nat = self.native = np.zeros(N_NATIVE, dtype=np.int64)
        nat[N_SPACE] = native.address(space._space)
        nat[N_STEP] = fn("cpSpaceStep", native.SPACE_DOUBLE)
        nat[N_EACH_ARBITER] = fn("cpSpaceEachCachedArbiter", native.EACH_ARBITER)
        nat[N_GET_ARBITER] = fn("pmSpaceArbiterIteratorFuncBatched", native.ARBITER_VISITOR)
        nat[N_ARBITER_REQ] = native.address(self._arbiter_req)
        nat[N_SET_VELOCITY] = fn("cpBodySetVelocity", native.BODY_VECT)
        nat[N_SET_ANGULAR] = fn("cpBodySetAngularVelocity", native.BODY_DOUBLE)
        nat[N_GET_ROTATION] = fn("cpBodyGetRotation", native.GET_BODY_VECT)
        nat[N_GET_POSITION] = fn("cpBodyGetPosition", native.GET_BODY_VECT)
        nat[N_GET_ANGLE] = fn("cpBodyGetAngle", native.GET_BODY_DOUBLE)
        nat[N_SET_POSITION] = fn("cpBodySetPosition", native.BODY_VECT)
        nat[N_SET_FILTER] = fn("cpShapeSetFilter", native.SHAPE_FILTER)

    @staticmethod
    def _request(fields, buf: pb.Buffer):
        req = pb.ffi.new("pmBatchedData *")
        req.fields = fields.value
        req.floatArray = buf._float_arr
        req.intArray = buf._int_arr
        return req
