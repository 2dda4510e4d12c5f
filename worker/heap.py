"""Keeps Python's cyclic garbage collector off a worker's long-lived objects.

After its first evaluation a worker holds some 110,000 to 150,000 objects that live as long as it does,
most of them numba's (its compiled kernels' types and metadata). Every pymunk object is in a reference
cycle (it holds a cffi handle to itself), so a world's bodies, shapes and joints are freed only by the
cyclic collector; at 300 robots a world's are promoted to the oldest generation while it runs, and each
full collection then traverses all the long-lived objects too: 124 ms, every third episode. Frozen, those
objects are skipped: the collector's time per 3000-step episode fell from 34.8 to 10.7 ms at 300 robots
and from 1.8 to 0.8 ms at 30 (measured with ``gc.callbacks``), and no result depends on it.
"""

from __future__ import annotations

import functools
import gc


@functools.cache
def settle() -> None:
    """Once per process, after the first evaluation compiled what it needs: collect what is garbage now
    (a frozen object is never freed), then freeze everything still alive into the permanent generation."""
    gc.collect()
    gc.freeze()
