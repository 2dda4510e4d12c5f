"""The one way worker code compiles a kernel.

``error_model="numpy"``: a float division by zero gives inf/NaN instead of raising, which removes the
zero check that otherwise stops LLVM from vectorising loops with a division. No fast-math flags: every
kernel keeps IEEE semantics (no reassociation, no contraction), so results are bit-identical on any CPU.

Compiled kernels are cached on disk. Numba invalidates a cached function only when its own file changes,
not when a helper it inlines from another file does, so the cache lives in a folder named after a hash of
all of ``worker``'s sources: any edit starts a fresh cache. ``NUMBA_CACHE_DIR`` still wins when set.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numba
from numba import njit, vectorize


def _source_hash() -> str:
    root = Path(__file__).resolve().parent
    digest = hashlib.sha256(numba.__version__.encode())
    for path in sorted(root.rglob("*.py")):
        digest.update(path.relative_to(root).as_posix().encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


if numba.config.USING_SVML:
    # SVML's vector maths rounds differently from the C library's scalar functions, CPU by CPU
    raise ImportError(
        "numba is using Intel's SVML, which makes results depend on the CPU: set "
        "NUMBA_DISABLE_INTEL_SVML=1 (or uninstall icc_rt) before starting swarmevo"
    )

if not os.environ.get("NUMBA_CACHE_DIR"):
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    numba.config.CACHE_DIR = str(base / "swarmevo" / f"numba-{_source_hash()}")


def kernel(fn=None, *, inline: bool = False, nrt: bool = True):
    """``inline``: inlined into its callers by numba. ``nrt=False``: compiled without numba's reference
    counting (its ``_nrt`` option, there since 0.4x), for a kernel that allocates nothing and only borrows
    the arrays it is given for the call; every array passed on or viewed otherwise costs an atomic
    increment and decrement. It cannot read a struct's fields (that needs NRT): hand it the arrays."""
    options = {"cache": True, "error_model": "numpy"}
    if inline:
        options["inline"] = "always"
    if not nrt:
        options["_nrt"] = False
    if fn is None:
        return lambda f: njit(**options)(f)
    return njit(**options)(fn)


def ufunc(signature: str):
    """A numpy ufunc of one scalar function (broadcasting, out=), cached on disk like a kernel and, like
    every kernel, without fast-math flags."""
    return vectorize([signature], cache=True)
