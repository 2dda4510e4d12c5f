"""Not one bit changes: every golden episode reproduces its metrics and its per-step hash exactly.

The file was recorded before the world's speed work (issue: the world at the speed of its physics); a
speed change must leave it as it is. Re-record it (``python -m tests.worker.golden.record``) only with a
change that means to alter behaviour, and say so in its commit.
"""

import json

import pytest

from tests.worker.golden.record import CASES, PATH, SEEDS, run_case
from worker.controllers.swarm import ProgramController
from worker.episode import run_episode
from worker.episode_loop import run_program
from worker.sim.config import WorldConfig
from worker.sim.world import World

GOLDEN = json.loads(PATH.read_text())


@pytest.mark.parametrize("name", sorted(CASES))
def test_golden_episodes_are_bit_identical(name):
    assert run_case(name) == GOLDEN[name]


def test_the_golden_episodes_exercise_the_events():
    scripted = [e["metrics"] for e in GOLDEN["scripted"]]
    assert sum(m["resources_collected"] for m in scripted) > 0 and sum(m["packages_unpacked"] for m in scripted) > 0
    composite = [e["metrics"] for e in GOLDEN["composite"]]
    # the random arbitrator hands robots to more than one leaf, so the tree's switching is covered
    assert (
        sum(min(m["steps_exploration"], m["steps_decomposition"] + m["steps_transportation"]) > 0 for m in composite)
        > 0
    )
    assert sum(m["collisions"] for m in composite) > 0


COMPILED = sorted(name for name in CASES if name != "scripted")


@pytest.mark.parametrize("name", COMPILED)
def test_the_compiled_loop_gives_the_golden_metrics(name):
    """``run_episode`` of a compiled controller runs the whole episode in ``episode_loop.run_program``'s compiled loop,
    which the hashing wrapper above cannot look into: its metrics must be the golden ones all the same."""
    steps, make = CASES[name]
    world = World()
    for episode in GOLDEN[name][:4]:
        controller = make(world, episode["seed"])
        assert isinstance(controller, ProgramController)
        assert run_episode(world, controller, episode["seed"], steps).as_dict() == episode["metrics"]


@pytest.mark.parametrize("name", ["scripted", "composite"])
def test_the_step_taken_part_by_part_gives_the_golden_hashes(name):
    """``bench sim`` times the step part by part, with pymunk's own ``Space.step``: the same bits."""
    assert run_case(name, seeds=SEEDS[:3], fused=False) == GOLDEN[name][:3]


def test_the_compiled_loop_refuses_a_controller_for_another_swarm():
    steps, make = CASES["single-b"]
    controller = make(World(), 0)  # for 30 robots
    with pytest.raises(ValueError, match="drives 30 robots, the world has 12"):
        run_program(World(WorldConfig(n_robots=12)), controller.program, 10)
