"""Lets one compiled function use the CPU's widest vectors, where LLVM by default stops at 256 bits.

On x86 CPUs with AVX-512, LLVM vectorises with 256-bit registers unless a function asks for more
(its ``prefer-vector-width`` attribute): wider registers can lower the clock of the whole core, which
costs more than it gains in loops that are not mostly arithmetic. A controller's forward pass is: its
rows of products and its tanh polynomials run in twice the lanes. The operations and their order are the
same at any width (no fast-math), so the results are bit-identical; a CPU without 512-bit vectors ignores
the attribute.
"""

from __future__ import annotations

from numba import types
from numba.extending import intrinsic

ATTRIBUTE = '"prefer-vector-width"="512"'


@intrinsic
def prefer_wide_vectors(typingctx):
    """Called first in a kernel (not inlined into others): its LLVM function gets ``ATTRIBUTE``."""
    sig = types.none()

    def codegen(context, builder, signature, args):
        # llvmlite accepts only the attributes it names; a string attribute renders as it is written.
        set.add(builder.function.attributes, ATTRIBUTE)
        return context.get_dummy_value()

    return sig, codegen
