"""``prefer_wide_vectors`` marks the kernel that calls it, and only that one, and changes no result."""

import re

import llvmlite.binding as llvm
import numpy as np
from numba import njit

from worker.wide_vectors import ATTRIBUTE, prefer_wide_vectors


@njit(inline="always")
def _weighted_sums(x, w):
    acc = np.zeros_like(x)
    for k in range(w.shape[0]):
        for r in range(x.shape[0]):
            acc[r] = acc[r] + w[k] * x[r]
    return acc


@njit
def wide(x, w):
    prefer_wide_vectors()
    return _weighted_sums(x, w)


@njit
def plain(x, w):
    return _weighted_sums(x, w)


def _compiled(dispatcher):
    sig = dispatcher.signatures[0]
    return dispatcher.inspect_llvm(sig), dispatcher.inspect_asm(sig)


def test_the_attribute_reaches_the_calling_function_only():
    x = np.random.default_rng(0).uniform(-1, 1, 100)
    w = np.random.default_rng(1).uniform(-1, 1, 7)
    assert np.array_equal(wide(x, w), plain(x, w))  # the same bits at any vector width
    wide_ir, wide_asm = _compiled(wide)
    plain_ir, plain_asm = _compiled(plain)
    assert ATTRIBUTE in wide_ir
    assert ATTRIBUTE not in plain_ir
    if "+avx512f" in llvm.get_host_cpu_features().flatten():  # where there are wider registers, it uses them
        assert re.search(r"%zmm\d+", wide_asm)
