"""The compiled loop behind ``services.es.normals`` (a module of its own so that numba loads only when an
ES first draws)."""

from numba import njit

import worker.jit  # noqa: F401  (sets numba's cache folder before the kernel below is compiled)


@njit(cache=True, nogil=True)
def fill(rng, out):
    # nogil: the stage loop draws generation g+1's normals on a thread while generation g is evaluated.
    for i in range(out.size):
        out[i] = rng.standard_normal()
