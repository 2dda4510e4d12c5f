"""Everything a simulation worker runs: the pymunk world, sensors, controllers and evaluation.

This package imports numpy, pymunk and numba only; nothing else of the project (see ARCHITECTURE.md).
"""
