"""Standard normals from a numpy Generator, the same numbers numpy's ``standard_normal`` gives, about
2.8 times faster.

Drawing λ·n normals is most of an ES generation's own cost (353,200 at λ = 400, n = 883: 4.3 ms by numpy
on the Zen 5 machine, 1.5 ms here). Numba's ``Generator.standard_normal`` is a port of numpy's ziggurat
(numpy/random/src/distributions/distributions.c) that drives the Generator's own bit generator through
its C function pointers, so it consumes the same raw numbers from the same state and leaves the Generator
exactly where numpy would; the tails use the same libm ``log1p`` and ``exp``. What is faster is only the
loop: numpy calls a C function per element through two more levels of indirection.
``tests/services/test_normals.py`` holds it to numpy's numbers, tails and wedges included.
"""

from __future__ import annotations

import numpy as np
from numba import njit

import worker.jit  # noqa: F401  (sets numba's cache folder before the kernel below is compiled)


@njit(cache=True, nogil=True)
def _fill(rng, out):
    # nogil: the stage loop draws generation g+1's normals on a thread while generation g is evaluated.
    for i in range(out.size):
        out[i] = rng.standard_normal()


def standard_normal(rng: np.random.Generator, shape) -> np.ndarray:
    """A fresh float64 array of ``shape`` filled as ``rng.standard_normal(shape)`` would fill it."""
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"expected a numpy Generator, got {type(rng).__name__}")
    out = np.empty(shape, dtype=np.float64)
    # numpy holds the bit generator's lock while it fills; so does this, for a Generator shared by threads.
    with rng.bit_generator.lock:
        _fill(rng, out.reshape(-1))
    return out
