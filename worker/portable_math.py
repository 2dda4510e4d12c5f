"""Element-wise transcendental functions that take one path on every x86-64 CPU.

numpy picks the code of ``np.cos``, ``np.arctan2``, ``np.hypot``, ``np.exp``, ``np.tanh`` … by the CPU it
runs on (its X86_V3 or X86_V4 SIMD loops, SVML on AVX-512), and each of those loops rounds the last bit
its own way. A world step is chaotic enough to turn one bit into another episode, so nothing that feeds
a result calls them on arrays: these ufuncs call the C library's scalar function for every element, as the
world's own kernels do. (glibc itself picks an FMA variant of sin, cos, atan2, exp and log on every CPU that
has FMA, which every x86-64 CPU since 2013 has; Chipmunk's physics depends on the same functions.)

They broadcast like numpy's own and return float64.
"""

from __future__ import annotations

import math

from worker.jit import ufunc


@ufunc("float64(float64)")
def cos(x):
    return math.cos(x)


@ufunc("float64(float64)")
def exp(x):
    return math.exp(x)


@ufunc("float64(float64, float64)")
def arctan2(y, x):
    return math.atan2(y, x)


@ufunc("float64(float64, float64)")
def hypot(x, y):
    return math.hypot(x, y)
