"""Bulk reads and writes of every body in a space through pymunk.batch, without per-call allocation.

``pymunk.batch.get_space_bodies`` allocates a request struct and a result buffer view on every call,
which costs more than the copy itself for our ~80 bodies. Here the request structs are built once; a
write is taken directly from the numpy array ``velocities`` (``Buffer.set_float_buf``), and ``records``
is a numpy view of the read buffer's own storage, which keeps its place because every read has the same
size (pymunk grows it only when a read needs more room, and then ``read`` refuses). A space whose bodies
change gets a new BodyIO; their record order changes anyway.
"""

from __future__ import annotations

import numpy as np
import pymunk
import pymunk.batch as pb

READ_FIELDS = pb.BodyFields.ANGLE | pb.BodyFields.POSITION | pb.BodyFields.VELOCITY | pb.BodyFields.ANGULAR_VELOCITY
WRITE_FIELDS = pb.BodyFields.VELOCITY | pb.BodyFields.ANGULAR_VELOCITY
ARBITER_FIELDS = pb.ArbiterFields.BODY_A_ID | pb.ArbiterFields.BODY_B_ID | pb.ArbiterFields.IS_FIRST_CONTACT
RECORD_WIDTH = 6  # angle, x, y, vx, vy, angular velocity (pymunk.batch packing order)


def body_ids(space: pymunk.Space) -> np.ndarray:
    """The ids of the space's bodies in native iteration order (the order of every batch record)."""
    buf = pb.Buffer()
    pb.get_space_bodies(space, pb.BodyFields.BODY_ID, buf)
    return np.frombuffer(buf.int_buf(), dtype=np.int64).copy()


class BodyIO:
    def __init__(self, space: pymunk.Space, n_bodies: int) -> None:
        self._space = space._space
        self._space_owner = space
        self.n = n_bodies
        self.velocities = np.zeros((n_bodies, 3))
        self._read_buf = pb.Buffer()
        self._write_buf = pb.Buffer()
        self._write_buf.set_float_buf(self.velocities.reshape(-1))
        self._read_req = self._request(READ_FIELDS, self._read_buf)
        self._write_req = self._request(WRITE_FIELDS, self._write_buf)
        self._each_body = pb.lib.cpSpaceEachBody
        self._get_fn = pb.ffi.addressof(pb.lib, "pmSpaceBodyGetIteratorFuncBatched")
        self._set_fn = pb.ffi.addressof(pb.lib, "pmSpaceBodySetIteratorFuncBatched")
        self._floats_read = self._read_buf._float_arr
        self._floats_written = self._write_buf._float_arr
        self._arbiters = pb.Buffer()
        arr = self._floats_read
        self._each_body(self._space, self._get_fn, self._read_req)
        if arr.num != n_bodies * RECORD_WIDTH:
            raise RuntimeError(f"space has {arr.num // RECORD_WIDTH} bodies, expected {n_bodies}")
        self._capacity = arr.max
        size = pb.ffi.sizeof("cpFloat") * arr.num
        self.records = np.frombuffer(pb.ffi.buffer(arr.arr, size), dtype=np.float64).reshape(n_bodies, RECORD_WIDTH)
        self._arbiter_req = self._request(ARBITER_FIELDS, self._arbiters)
        self._arbiter_ints = self._arbiters._int_arr
        self._arbiter_storage = None  # (pointer, capacity) the view below was made for
        self._arbiter_view = NO_ARBITERS
        self._each_arbiter = pb.lib.cpSpaceEachCachedArbiter
        self._arbiter_fn = pb.ffi.addressof(pb.lib, "pmSpaceArbiterIteratorFuncBatched")

    @staticmethod
    def _request(fields, buf: pb.Buffer):
        req = pb.ffi.new("pmBatchedData *")
        req.fields = fields.value
        req.floatArray = buf._float_arr
        req.intArray = buf._int_arr
        return req

    def read(self) -> np.ndarray:
        """Fill ``records`` (n × 6) from the space."""
        arr = self._floats_read
        arr.num = 0
        self._each_body(self._space, self._get_fn, self._read_req)
        if arr.num != self.n * RECORD_WIDTH or arr.max != self._capacity:
            raise RuntimeError(f"space has {arr.num // RECORD_WIDTH} bodies, BodyIO was built for {self.n}")
        return self.records

    def write(self) -> None:
        """Apply ``velocities`` (n × 3) to the space's bodies."""
        arr = self._floats_written
        arr.num = 0
        self._each_body(self._space, self._set_fn, self._write_req)
        arr.num = arr.max

    def arbiters(self) -> np.ndarray:
        """Flat (body A id, body B id, first contact) triples of the space's arbiters.

        A view of pymunk's own storage, remade only when pymunk has grown it, and valid until the next
        call: making a buffer object and an array from it every step cost more than the read.
        """
        ints = self._arbiter_ints
        ints.num = 0
        self._each_arbiter(self._space, self._arbiter_fn, self._arbiter_req)
        if ints.num == 0:
            return NO_ARBITERS
        storage = (int(pb.ffi.cast("uintptr_t", ints.arr)), ints.max)
        if storage != self._arbiter_storage:
            size = pb.ffi.sizeof("uintptr_t") * ints.max
            self._arbiter_view = np.frombuffer(pb.ffi.buffer(ints.arr, size), dtype=np.int64)
            self._arbiter_storage = storage
        return self._arbiter_view[:ints.num]


NO_ARBITERS = np.zeros(0, dtype=np.int64)
