"""Python's float modulo, to the bit, without libm's fmod on the common path.

The robots' headings are pymunk's unwrapped body angles, which grow without bound as a robot turns, so every
bearing reduces a large angle modulo 2π; libm's fmod is an iterative call of about 30 ns. fmod's result
x − q·m (q = trunc(x/m)) is always representable, so one fused multiply-add with the right q returns it
exactly; a q that the division rounded off by one is recognised by the result falling outside fmod's range,
and then fmod itself is called. Python's sign adjustment follows (CPython's float_divmod, as numba's ``%``).
"""

from __future__ import annotations

import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

from worker.jit import kernel


@intrinsic
def fma(typingctx, a, b, c):
    """a·b + c rounded once (LLVM's llvm.fma: the instruction where the CPU has it, else libm's exact fma)."""
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        d = ir.DoubleType()
        fn = builder.module.declare_intrinsic("llvm.fma", [d], ir.FunctionType(d, [d, d, d]))
        return builder.call(fn, args)

    return sig, codegen


@kernel(inline=True)
def py_mod(x, m):
    """``x % m`` for a positive finite ``m``, bit for bit as Python (and numba) compute it."""
    if not abs(x) < 1e15:  # NaN, ±inf, or a quotient past exact integers: fmod itself
        return x % m
    q = np.trunc(x / m)
    r = fma(-q, m, x)  # exact when q is fmod's quotient, for then x − q·m is fmod's representable result
    if x >= 0.0:
        if not 0.0 <= r < m:  # q one too large or too small
            return x % m
    elif not -m < r <= 0.0:
        return x % m
    if r == 0.0:
        return 0.0  # a zero remainder takes the sign of m
    return r + m if r < 0.0 else r
