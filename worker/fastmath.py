"""A tanh built from IEEE-exact operations only, so every CPU computes the same bits.

libm's tanh can differ between platforms in the last bit, and an episode is chaotic enough to amplify
that; it is also a scalar call that blocks vectorisation. This one has no branch, no table and no libm
call: exp(−2|x|) = (exp(−|x|/32))^64, the inner exp a degree-13 Taylor polynomial on [−0.61, 0].
Absolute error below 1e-14 (checked against numpy in the tests).
"""

from __future__ import annotations

from worker.jit import kernel


@kernel(inline=True)
def tanh(x):
    a = x if x > 0.0 else -x
    a = a if a < 19.5 else 19.5  # beyond 19.5, (1 − e)/(1 + e) rounds to exactly 1
    y = a * (-1.0 / 32.0)
    p = 1.0 / 6227020800.0
    p = p * y + 1.0 / 479001600.0
    p = p * y + 1.0 / 39916800.0
    p = p * y + 1.0 / 3628800.0
    p = p * y + 1.0 / 362880.0
    p = p * y + 1.0 / 40320.0
    p = p * y + 1.0 / 5040.0
    p = p * y + 1.0 / 720.0
    p = p * y + 1.0 / 120.0
    p = p * y + 1.0 / 24.0
    p = p * y + 1.0 / 6.0
    p = p * y + 0.5
    p = p * y + 1.0
    p = p * y + 1.0
    p = p * p
    p = p * p
    p = p * p
    p = p * p
    p = p * p
    p = p * p
    t = (1.0 - p) / (1.0 + p)
    return t if x >= 0.0 else -t
