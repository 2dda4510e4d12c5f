"""A borrowed array is its owner's memory: what a kernel writes through it, the owner reads, in every shape
and dtype the world's structs hold. (That the structs' episodes keep their bits is tests/worker/test_golden.py.)"""

import numba
import numpy as np
import pytest

from worker.sim.borrowed import borrowed


@numba.njit
def _write_through(a, value):
    b = borrowed(a)
    b.ravel()[b.size - 1] = value
    return b.shape == a.shape


@pytest.mark.parametrize(
    "owner, value",
    [
        (np.zeros(5), 2.5),
        (np.zeros((3, 4)), -1.0),
        (np.zeros((2, 3, 6)), 7.0),
        (np.zeros(4, np.int64), 9),
        (np.zeros(3, np.int32), 4),
        (np.zeros(6, np.int8), 3),
        (np.zeros(3, np.bool_), True),
    ],
)
def test_a_borrowed_array_is_its_owners_memory(owner, value):
    assert _write_through(owner, value)
    assert owner.ravel()[-1] == value and not owner.ravel()[:-1].any()
