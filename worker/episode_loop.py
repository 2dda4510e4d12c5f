"""The fused loop of a compiled controller and the world: many whole steps in one compiled call.

It sits above both halves it joins, so that the world (``sim/``) never imports the controllers
(``controllers/``): the world offers ``World.run_loop`` for any compiled loop of this shape, and this
module gives it the one that runs a ``controllers.program.Program`` before each step. Python comes in only
for a body event or the next coverage samples; the bits are those of ``World.step`` with the program's
actions, one step at a time.
"""

from __future__ import annotations

import numpy as np

from worker.controllers.program import Program, run_arrays
from worker.jit import kernel
from worker.sim.kernels import QUIET, step
from worker.sim.world import World


@kernel
def run_steps(st, program, samples, row, steps, dt):
    """Up to ``steps`` whole steps under a compiled controller (``Program.arrays``), coverage rows from
    ``row`` on. Returns (steps done, QUIET) after all of them, or stops after the first step whose bodies
    Python must remove or make: (steps done including it, BODIES)."""
    for i in range(steps):
        run_arrays(program, st.obs)
        what = step(st, program.wheels, program.gripper, program.subtask, samples, row + i, dt)
        if what != QUIET:
            return i + 1, what
    return steps, QUIET


def run_program(world: World, program: Program, steps: int) -> np.ndarray:
    """``steps`` steps of ``world`` under ``program``; returns the last observation."""
    if program.n != world.config.n_robots:  # compiled code checks no bounds: refuse before it runs
        raise ValueError(f"the controller drives {program.n} robots, the world has {world.config.n_robots}")
    return world.run_loop(run_steps, program.arrays, steps)
