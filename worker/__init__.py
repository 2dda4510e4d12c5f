"""Everything a simulation worker runs: the pymunk world, sensors, controllers and evaluation.

This package imports numpy, pymunk and numba only; nothing else of the project (see ARCHITECTURE.md).
"""

import os

# Intel's SVML would give numba's maths CPU-dependent roundings (see worker/portable_math.py).
os.environ.setdefault("NUMBA_DISABLE_INTEL_SVML", "1")
