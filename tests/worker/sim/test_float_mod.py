"""py_mod is Python's float modulo to the bit, on the angles the bearings reduce and on hard cases."""

import math

import numpy as np
from numba import njit

from worker.sim.float_mod import py_mod


@njit
def _mods(xs, m, out):
    for i in range(xs.shape[0]):
        out[i] = py_mod(xs[i], m)


def _check(xs, m):
    out = np.empty_like(xs)
    _mods(xs, m, out)
    expected = np.array([x % m for x in xs.tolist()])
    assert out.tobytes() == expected.tobytes()  # the bits, zeros' signs included


def test_python_modulo_to_the_bit_on_unwrapped_headings_and_near_multiples():
    rng = np.random.default_rng(4)
    two_pi = 2.0 * math.pi
    headings = rng.uniform(-1e4, 1e4, 200_000)
    k = rng.integers(-(10**6), 10**6, 50_000).astype(np.float64)
    near_multiples = np.concatenate([k * two_pi, np.nextafter(k * two_pi, np.inf), np.nextafter(k * two_pi, -np.inf)])
    tiny = np.array([0.0, -0.0, 5e-324, -5e-324, 1e-300, -1e-300, two_pi, -two_pi, math.pi, -math.pi])
    for xs in (headings, near_multiples, tiny, rng.uniform(-1e16, 1e16, 1000)):
        _check(xs, two_pi)
    _check(rng.uniform(-50, 50, 10_000), 0.1)  # another modulus, quotients the division often rounds


def test_non_finite_values_fall_back_to_fmod():
    out = np.empty(3)
    _mods(np.array([np.nan, np.inf, -np.inf]), 2.0 * math.pi, out)
    assert np.isnan(out).all()
