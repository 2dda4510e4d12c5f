"""SPEC §9.6: the same seed gives a bit-identical episode; different seeds give different layouts."""

import numpy as np

from worker.controllers.artefact import elman_artefact
from worker.controllers.swarm import SingleController
from worker.seeding import generator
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
