"""Not one bit changes: every golden episode reproduces its metrics and its per-step hash exactly.

The file was recorded before the world's speed work (issue: the world at the speed of its physics); a
speed change must leave it as it is. Re-record it (``python -m tests.worker.golden.record``) only with a
change that means to alter behaviour, and say so in its commit.
"""

import json

import pytest

from tests.worker.golden.record import CASES, PATH, run_case

GOLDEN = json.loads(PATH.read_text())


@pytest.mark.parametrize("name", sorted(CASES))
def test_golden_episodes_are_bit_identical(name):
    assert run_case(name) == GOLDEN[name]


def test_the_golden_episodes_exercise_the_events():
    scripted = [e["metrics"] for e in GOLDEN["scripted"]]
    assert sum(m["resources_collected"] for m in scripted) > 0 and sum(m["packages_unpacked"] for m in scripted) > 0
    composite = [e["metrics"] for e in GOLDEN["composite"]]
    # the random arbitrator hands robots to more than one leaf, so the tree's switching is covered
    assert sum(min(m["steps_exploration"], m["steps_decomposition"] + m["steps_transportation"]) > 0
               for m in composite) > 0
    assert sum(m["collisions"] for m in composite) > 0
