"""SPEC §9.7: the task is solvable — the reference policy's average over 20 layouts in 6000 steps."""

import multiprocessing
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest

from worker.episode import run_scripted
from worker.sim.world import World


def _scripted(seeds) -> list:
    w = World()
    return [run_scripted(w, seed, 6000) for seed in seeds]


@pytest.mark.slow
def test_reference_policy_meets_the_bar_over_20_layouts():
    # the 20 episodes in two processes, on both cores (each episode is the same wherever it runs)
    with ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("spawn")) as pool:
        halves = list(pool.map(_scripted, [range(1000, 1010), range(1010, 1020)]))
    results = halves[0] + halves[1]
    collected = np.mean([r.resources_collected for r in results])
    unpacked = np.mean([r.packages_unpacked for r in results])
    assert collected >= 15, collected
    assert unpacked >= 1, unpacked
