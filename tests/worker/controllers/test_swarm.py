import numpy as np

from tests.worker.controllers.test_artefact import _composite
from worker.controllers import artefact as art
from worker.controllers.swarm import SingleController, TreeController
from worker.sim import observation as ob


def _tree(bias):
    doc = _composite()
    n = len(doc["genome"])
    genome = np.zeros(n)
    genome[-3:] = bias  # b_out of the arbitrator decides the child while weights are zero
    doc["genome"] = genome.tolist()
    for child in doc["children"]:
        child["genome"] = list(np.random.default_rng(1).uniform(-1, 1, len(child["genome"])))
    return art.from_dict(doc)


def test_arbitrator_picks_the_child_with_the_highest_output():
    for k in range(3):
        bias = [-0.5, -0.5, -0.5]
        bias[k] = 0.5
        ctl = TreeController(_tree(bias), 4)
        obs = np.random.default_rng(0).uniform(-1, 1, (4, ob.N_OBS))
        wheels, gripper, subtask = ctl.act(obs)
        assert np.all(subtask == k)
        assert np.all(gripper == (k == ob.TRANSPORTATION))
        assert np.all(np.abs(wheels) <= 5.0)


def test_only_the_active_leaf_advances_its_hidden_state():
    ctl = TreeController(_tree([0.5, -0.5, -0.5]), 2)
    obs = np.random.default_rng(0).uniform(-1, 1, (2, ob.N_OBS))
    ctl.act(obs)
    explore, decompose, transport = ctl.root.children
    assert np.any(explore.net.hidden_t != 0)
    assert np.all(decompose.net.hidden_t == 0) and np.all(transport.net.hidden_t == 0)


def test_single_a_grips_always_and_single_b_by_its_third_output():
    rng = np.random.default_rng(2)
    obs = rng.uniform(-1, 1, (6, ob.N_OBS))
    a = SingleController(art.elman_artefact("single-a", rng.uniform(-1, 1, 862), 0.05), 6)
    assert np.all(a.act(obs)[1])
    b = SingleController(art.elman_artefact("single-b", rng.uniform(-1, 1, 883), 0.05), 6)
    wheels, gripper, _ = b.act(obs)
    assert np.array_equal(gripper, b.net.out[:, 2] > 0)
    assert np.array_equal(wheels, 5.0 * b.net.out[:, :2])
