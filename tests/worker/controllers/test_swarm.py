import numpy as np
import pytest

from tests.worker.controllers.test_artefact import _composite
from worker.controllers import artefact as art
from worker.controllers.program import WIDE_FROM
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
    program = ctl.program  # pre-order: the arbitrator, then exploration, decomposition, transportation
    explore, decompose, transport = (program.hidden(q) for q in (1, 2, 3))
    assert np.any(explore != 0)
    assert np.all(decompose == 0) and np.all(transport == 0)


def test_single_a_grips_always_and_single_b_by_its_third_output():
    rng = np.random.default_rng(2)
    obs = rng.uniform(-1, 1, (6, ob.N_OBS))
    a = SingleController(art.elman_artefact("single-a", rng.uniform(-1, 1, 862), 0.05), 6)
    assert np.all(a.act(obs)[1])
    b = SingleController(art.elman_artefact("single-b", rng.uniform(-1, 1, 883), 0.05), 6)
    wheels, gripper, _ = b.act(obs)
    out = b.program.outputs(0)
    assert np.array_equal(gripper, out[:, 2] > 0)
    assert np.array_equal(wheels, 5.0 * out[:, :2])


@pytest.mark.parametrize("n", [7, WIDE_FROM + 3], ids=["narrow", "wide"])
def test_the_compiled_tree_equals_the_per_network_reference_to_the_bit(n):
    """Program (one call per step) against SwarmElman (one call per network), on a tree with an inner
    arbitrator, random weights and a random walk of observations: same hidden states, outputs and drive,
    whether the swarm is small enough for 256-bit lanes or runs in 512-bit ones (``run_program_wide``)."""
    from worker.controllers.elman import SwarmElman
    from worker.controllers.swarm import input_columns

    rng = np.random.default_rng(1)
    doc = _composite()
    inner = _composite()
    doc["children"][1] = inner  # decomposition replaced by a nested arbitrator over the three leaves
    for node in (doc, inner, *doc["children"], *inner["children"]):
        node["genome"] = list(rng.uniform(-1, 1, len(node["genome"])))
    tree = art.from_dict(doc)
    ctl = TreeController(tree, n)

    def nets(a):  # reference networks in pre-order, each with its own arrays
        prev = tuple(f"prev_out{i}" for i in range(a.outputs)) if a.kind == "composite" else ()
        out = [(a, SwarmElman(a.genome, a.shape, input_columns(a.inputs, prev), n))]
        for c in a.children:
            out += nets(c)
        return out

    ref = nets(tree)

    def step(q, obs, active, wheels, gripper, subtask):
        a, net = ref[q]
        if a.kind == "composite":
            y = net.forward(np.hstack([obs, net.out]), active)
            choice = np.argmax(y, axis=1)
            q_child = q + 1
            for k, child in enumerate(a.children):
                mask = active & (choice == k)
                if mask.any():
                    step(q_child, obs, mask, wheels, gripper, subtask)
                q_child += len(nets(child))
        else:
            y = net.forward(obs, active)
            wheels[active] = 5.0 * y[active, :2]
            subtask[active] = ("exploration", "decomposition", "transportation").index(a.task)
            gripper[active] = a.task == "transportation"

    wheels, gripper, subtask = np.zeros((n, 2)), np.zeros(n, bool), np.zeros(n, np.int64)
    obs = rng.uniform(-1, 1, (n, ob.N_OBS))
    used = set()
    for _ in range(200):
        obs = np.clip(obs + rng.normal(0, 0.3, obs.shape), -1, 1)
        w, g, s = ctl.act(obs)
        step(0, obs, np.ones(n, bool), wheels, gripper, subtask)
        assert np.array_equal(w, wheels) and np.array_equal(g, gripper) and np.array_equal(s, subtask)
        used |= set(s.tolist())
    for q, (_, net) in enumerate(ref):
        assert np.array_equal(ctl.program.hidden(q), net.hidden_t) and np.array_equal(ctl.program.outputs(q), net.out)
    assert used == {0, 1, 2}
