"""Standard normals from a numpy Generator, the same numbers numpy's ``standard_normal`` gives, about
2.8 times faster.

Drawing λ·n normals is most of an ES generation's own cost (353,200 at λ = 400, n = 883: 3.4 to 4.4 ms by
numpy on the Zen 5 machine, 1.5 ms here). Numba's ``Generator.standard_normal`` is a port of numpy's
ziggurat (numpy/random/src/distributions/distributions.c) that drives the Generator's own bit generator
through its C function pointers, so it consumes the same raw numbers from the same state and leaves the
Generator exactly where numpy would; the tails use the same libm ``log1p`` and ``exp``. What is faster is
only the loop: numpy calls a C function per element through more levels of indirection.
``tests/services/es/test_normals.py`` holds it to numpy's numbers, tails and wedges included.
"""

from __future__ import annotations

import numpy as np


def standard_normal(rng: np.random.Generator, shape) -> np.ndarray:
    """A fresh float64 array of ``shape`` filled as ``rng.standard_normal(shape)`` would fill it."""
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"expected a numpy Generator, got {type(rng).__name__}")
    # Imported here: numba takes 0.2 s to import, which the CLI's client commands need not pay.
    from services.es.normals_kernel import fill

    out = np.empty(shape, dtype=np.float64)
    # numpy holds the bit generator's lock while it fills; so does this, for a Generator shared by threads.
    with rng.bit_generator.lock:
        fill(rng, out.reshape(-1))
    return out
