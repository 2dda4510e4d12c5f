"""Arrays stored in a compiled struct without their owner, so that reading them costs no reference count.

Every field a kernel reads from a struct (``numba.experimental.structref``) is an atomic increment, and a
decrement when it is done: about 250 of them a world step, a few µs. A borrowed array is the same memory
with a null meminfo, which numba's reference counting skips. Whoever builds the struct keeps the owners
alive for as long as the struct is used (``World``, ``Program``: the numpy arrays are their attributes).
"""

from __future__ import annotations

import numba
from numba import types
from numba.extending import intrinsic

from worker.jit import kernel


@intrinsic
def data_pointer(typingctx, arr):
    """A C-contiguous array's data as a typed pointer."""
    if not isinstance(arr, types.Array) or arr.layout != "C":
        return None
    sig = types.CPointer(arr.dtype)(arr)

    def codegen(context, builder, signature, args):
        return context.make_array(signature.args[0])(context, builder, args[0]).data

    return sig, codegen


@kernel(inline=True)
def borrowed(a):
    """``a``'s memory as an array that owns nothing: its owner must outlive it."""
    return numba.carray(data_pointer(a), a.shape)
