"""The world as a PettingZoo ParallelEnv: PettingZoo's own API and seed tests, the reward as each robot's part
of ΣD_ir, truncation at M, the options, and an evolved artefact driving it."""

import numpy as np
import pytest

pytest.importorskip("pettingzoo")

from pettingzoo.test import parallel_api_test, parallel_seed_test  # noqa: E402

from services.playback.env import ForagingEnv  # noqa: E402
from worker.controllers.swarm import controller_from_artefact  # noqa: E402
from worker.episode import run_episode  # noqa: E402
from worker.seeding import generator  # noqa: E402
from worker.sim.config import WorldConfig  # noqa: E402
from worker.sim.observation import COLLECTED  # noqa: E402
from worker.sim.scripted import ScriptedPolicy  # noqa: E402
from worker.sim.world import World  # noqa: E402


def test_pettingzoo_api_test():
    parallel_api_test(ForagingEnv(n_robots=6, steps=60), num_cycles=80)


def test_pettingzoo_seed_test():
    parallel_seed_test(lambda: ForagingEnv(n_robots=6, steps=40))


def test_options_choose_the_swarm_the_length_and_the_layout():
    env = ForagingEnv()
    obs, _ = env.reset(options={"n_robots": 8, "steps": 5, "layout_seed": 4})
    assert env.agents == [f"robot_{i}" for i in range(8)] and obs["robot_7"].shape == (20,)
    for t in range(5):
        obs, rewards, terminations, truncations, _ = env.step({a: np.zeros(3) for a in env.agents})
        assert all(truncations.values()) == (t == 4) and not any(terminations.values())
    assert env.agents == []
    again, _ = env.reset(seed=4)
    assert np.array_equal(again["robot_0"], env.reset(options={"layout_seed": 4})[0]["robot_0"])


def _e(world) -> np.ndarray:
    """E of every resource slot, as SPEC §5 defines it: outside the nest, 0 once collected."""
    e = np.maximum(0.0, world.res_pos[:, 0] - world.config.nest_width)
    e[world.res_state == COLLECTED] = 0.0
    return e


def test_each_robots_reward_is_the_way_home_of_the_resource_it_carries():
    """The scripted policy collects and unpacks; every step, each robot's reward is the decrease of E of the
    resource it held when the step began, and zero for a robot holding nothing. Over the episode the rewards
    are the carried part of ΣD_ir (the rest: resources pushed without being held, a few per cent here)."""
    env = ForagingEnv(steps=1500)
    obs, _ = env.reset(seed=2)
    policy = ScriptedPolicy(env.world, generator(2, 0))
    total = 0.0
    for _ in range(1500):
        wheels, gripper, _ = policy.act(np.stack([obs[a] for a in env.possible_agents]))
        holding, before = env.world.holding.copy(), _e(env.world)
        actions = {
            a: np.array([wheels[i, 0], wheels[i, 1], 1.0 if gripper[i] else -1.0])
            for i, a in enumerate(env.possible_agents)
        }
        obs, rewards, _, _, _ = env.step(actions)
        after = _e(env.world)
        expected = np.where(holding >= 0, before[holding] - after[holding], 0.0)
        assert np.array_equal([rewards[a] for a in env.possible_agents], expected)
        total += expected.sum()
    result = env.world.result()
    assert result.resources_collected > 0 and result.packages_unpacked > 0
    assert total == pytest.approx(result.sum_d_ir, rel=0.05)


def test_an_evolved_network_drives_the_env_as_it_drives_the_world():
    from worker.controllers.artefact import elman_artefact
    from worker.controllers.tasks import TASKS

    spec = TASKS["single-b"]
    n_genes = 20 * len(spec.inputs) + 20 * 20 + 20 + 3 * 20 + 3
    artefact = elman_artefact("single-b", generator(9, 9).uniform(-1, 1, n_genes), 0.05)
    env = ForagingEnv(steps=300)
    obs, _ = env.reset(seed=6)
    ctl = controller_from_artefact(artefact, 30)
    ctl.reset()
    while env.agents:
        wheels, gripper, _ = ctl.act(np.stack([obs[a] for a in env.possible_agents]))
        actions = {
            a: np.array([wheels[i, 0], wheels[i, 1], 1.0 if gripper[i] else -1.0])
            for i, a in enumerate(env.possible_agents)
        }
        obs, *_ = env.step(actions)
    reference = run_episode(World(WorldConfig()), controller_from_artefact(artefact, 30), 6, 300)
    assert env.world.result().resources_collected == reference.resources_collected
    assert env.world.result().sum_d_ir == reference.sum_d_ir
