"""SPEC §9.6: the same seed gives a bit-identical episode; different seeds give different layouts."""

import numpy as np
import pytest

from worker.controllers.artefact import elman_artefact
from worker.controllers.swarm import SingleController
from worker.episode_loop import run_program
from worker.seeding import generator
from worker.sim.scripted import ScriptedPolicy
from worker.sim.world import World


def _roll(seed: int, steps: int = 400):
    w = World()
    genome = generator(11).uniform(-1, 1, 883)
    ctl = SingleController(elman_artefact("single-b", genome, 0.05), w.config.n_robots)
    obs = w.reset(seed)
    frames = [obs.copy()]
    for _ in range(steps):
        obs = w.step(*ctl.act(obs))
        frames.append(np.concatenate([obs.ravel(), w.robot_pos.ravel(), w.res_pos.ravel(), w.pkg_pos.ravel()]))
    return frames, w.result()


def test_same_seed_is_bit_identical_step_by_step():
    a, ra = _roll(5)
    b, rb = _roll(5)
    assert len(a) == len(b)
    for x, y in zip(a, b):
        assert x.tobytes() == y.tobytes()
    assert ra == rb


def test_different_seeds_give_different_episodes():
    a, _ = _roll(5, 10)
    b, _ = _roll(6, 10)
    assert a[0].tobytes() != b[0].tobytes()


def test_a_step_from_action_rows_is_the_same_step_fused_or_in_parts():
    """``step_actions`` (the env's path: (left, right, gripper) rows, rewards in compiled code) gives the bits
    of ``step`` with the same commands, fused or part by part, grips and collections included."""
    worlds = [World() for _ in range(3)]
    worlds[2].fused = False
    obs = [w.reset(2).copy() for w in worlds]
    policy = ScriptedPolicy(worlds[0], generator(2, 0))
    n = worlds[0].config.n_robots
    rewards = [np.zeros(n), np.zeros(n)]
    for _ in range(1200):
        wheels, gripper, subtask = policy.act(obs[0])
        actions = np.column_stack([wheels, np.where(gripper, 1.0, -1.0)])
        obs[0] = worlds[0].step(wheels, gripper, subtask)
        for w, r, k in ((worlds[1], rewards[0], 1), (worlds[2], rewards[1], 2)):
            obs[k] = w.step_actions(actions, subtask, r)
        assert obs[0].tobytes() == obs[1].tobytes() == obs[2].tobytes()
        assert rewards[0].tobytes() == rewards[1].tobytes()
    assert worlds[0].result() == worlds[1].result() == worlds[2].result()
    assert worlds[0].result().resources_collected > 0


def test_a_step_from_action_rows_refuses_a_matrix_of_another_shape():
    w = World()
    w.reset(0)
    n = w.config.n_robots
    for bad in (np.zeros((n - 1, 3)), np.zeros((n, 2)), np.zeros((n, 3), dtype=np.float32), np.zeros((3, n)).T):
        with pytest.raises(ValueError, match="actions must be"):
            w.step_actions(bad, np.full(n, -1), np.zeros(n))


def test_a_compiled_run_in_slices_is_the_run_in_one_go():
    """``episode_loop.run_program`` continues an episode where the last call stopped (``bench scaling``
    takes turns between swarm sizes this way): slices of uneven length give the bits of one call, and of a
    step at a time."""
    genome = generator(11).uniform(-1, 1, 883)
    ends = []
    for slices in ((400,), (1, 99, 150, 150), None):
        w = World()
        ctl = SingleController(elman_artefact("single-b", genome, 0.05), w.config.n_robots)
        obs = w.reset(5)
        ctl.reset()
        if slices is None:
            for _ in range(400):
                obs = w.step(*ctl.act(obs))
        else:
            for n in slices:
                obs = run_program(w, ctl.program, n)
        ends.append((np.concatenate([obs.ravel(), w.robot_pos.ravel(), w.res_pos.ravel()]).tobytes(), w.result()))
    assert ends[0] == ends[1] == ends[2]
    assert ends[0][1].steps == 400
