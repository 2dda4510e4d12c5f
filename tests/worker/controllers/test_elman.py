import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numba import njit

from worker.controllers.elman import ElmanShape, SwarmElman, split_genome
from worker.fastmath import tanh


@njit
def _tanh_all(x, out):
    for i in range(x.shape[0]):
        out[i] = tanh(x[i])


def test_tanh_is_accurate_odd_and_bounded():
    x = np.concatenate([np.linspace(-30, 30, 100001), np.geomspace(1e-300, 1, 500), -np.geomspace(1e-300, 1, 500)])
    out = np.empty_like(x)
    _tanh_all(x, out)
    assert np.max(np.abs(out - np.tanh(x))) < 1e-14
    assert np.all(np.abs(out) <= 1.0)
    pos = np.linspace(0, 30, 1001)
    a, b = np.empty_like(pos), np.empty_like(pos)
    _tanh_all(pos, a)
    _tanh_all(-pos, b)
    assert np.array_equal(a, -b)


@pytest.mark.parametrize("shape", [ElmanShape(10, 10, 2), ElmanShape(20, 20, 3), ElmanShape(6, 10, 3)])
def test_gene_counts_follow_the_spec(shape):
    assert {(10, 10, 2): 232, (20, 20, 3): 883, (6, 10, 3): 203}[
        (shape.n_inputs, shape.n_hidden, shape.n_outputs)
    ] == shape.n_genes


def _reference(genome, shape, xs):
    w_in, w_rec, b_h, w_out, b_out = split_genome(genome, shape)
    h = np.zeros(shape.n_hidden)
    ys = []
    for x in xs:
        h = np.tanh(w_in @ x + w_rec @ h + b_h)
        ys.append(np.tanh(w_out @ h + b_out))
    return np.array(ys)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**31), n=st.integers(1, 40))
def test_swarm_network_matches_a_per_robot_reference(seed, n):
    rng = np.random.default_rng(seed)
    shape = ElmanShape(5, 7, 3)
    genome = rng.uniform(-1, 1, shape.n_genes)
    cols = np.array([4, 0, 2, 19, 7])
    net = SwarmElman(genome, shape, cols, n)
    obs_seq = rng.uniform(-1, 1, (6, n, 20))
    outs = np.array([net.forward(o).copy() for o in obs_seq])  # (T, n, O)
    for r in range(n):
        ref = _reference(genome, shape, obs_seq[:, r, cols])
        assert np.allclose(outs[:, r], ref, atol=1e-13)


def test_inactive_robots_keep_hidden_state_and_outputs():
    rng = np.random.default_rng(0)
    shape = ElmanShape(3, 4, 2)
    net = SwarmElman(rng.uniform(-1, 1, shape.n_genes), shape, np.arange(3), 2)
    obs = rng.uniform(-1, 1, (2, 20))
    net.forward(obs)
    h1 = net.hidden_t[:, 1].copy()
    y1 = net.out[1].copy()
    net.forward(obs, np.array([True, False]))
    assert np.array_equal(net.hidden_t[:, 1], h1) and np.array_equal(net.out[1], y1)
    assert not np.array_equal(net.hidden_t[:, 0], h1)  # robot 0 advanced (same input, new state)


def test_wrong_genome_length_is_refused():
    with pytest.raises(ValueError, match="expected"):
        split_genome(np.zeros(10), ElmanShape(10, 10, 2))
