"""SPEC §9.7: the task is solvable — the reference policy's average over 20 layouts in 6000 steps."""

import numpy as np
import pytest

from worker.episode import run_scripted
from worker.sim.world import World


@pytest.mark.slow
def test_reference_policy_meets_the_bar_over_20_layouts():
    w = World()
    results = [run_scripted(w, seed, 6000) for seed in range(1000, 1020)]
    collected = np.mean([r.resources_collected for r in results])
    unpacked = np.mean([r.packages_unpacked for r in results])
    assert collected >= 15, collected
    assert unpacked >= 1, unpacked
