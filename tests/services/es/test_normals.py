"""The ES's normals are numpy's own: the same numbers, and the Generator left in the same state."""

import threading

import numpy as np
import pytest

from services.es.normals import standard_normal

ZIGGURAT_R = 3.6541528853610088
"""numpy's ziggurat edge: a |value| beyond it comes only from the tail's loop (log1p of two uniforms)."""


@pytest.mark.parametrize("shape", [(400, 883), 1, 7, (3, 0), (2, 3, 5)])
def test_same_numbers_and_state_as_numpy(shape):
    for seed in range(8):
        ours, numpy_ = np.random.default_rng(seed), np.random.default_rng(seed)
        a, b = standard_normal(ours, shape), numpy_.standard_normal(shape)
        assert a.shape == b.shape and a.dtype == np.float64
        assert np.array_equal(a, b)
        assert ours.integers(0, 2**62, size=4).tolist() == numpy_.integers(0, 2**62, size=4).tolist()


def test_tails_and_wedges_match_numpy():
    # 4 million draws: about 1 in 140 leaves the ziggurat's fast path (a wedge's exp test or the tail),
    # about 1 in 3800 ends in the tail's loop
    ours, numpy_ = np.random.default_rng(2026), np.random.default_rng(2026)
    a, b = standard_normal(ours, 4_000_000), numpy_.standard_normal(4_000_000)
    assert int((np.abs(a) > ZIGGURAT_R).sum()) > 100
    assert np.array_equal(a, b)


def test_other_bit_generators():
    for bits in (np.random.SFC64, np.random.Philox, np.random.MT19937):
        a = standard_normal(np.random.Generator(bits(5)), 10_000)
        assert np.array_equal(a, np.random.Generator(bits(5)).standard_normal(10_000))


def test_threads_sharing_a_generator_get_numpys_numbers_between_them():
    rng = np.random.default_rng(9)
    parts = []
    threads = [threading.Thread(target=lambda: parts.append(standard_normal(rng, 50_000))) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    # each fill holds the bit generator's lock, so the four are four whole consecutive runs of the stream
    reference = np.random.default_rng(9).standard_normal(200_000).reshape(4, 50_000)
    assert sorted(p.tobytes() for p in parts) == sorted(r.tobytes() for r in reference)


def test_refuses_what_is_not_a_generator():
    with pytest.raises(TypeError, match="numpy Generator"):
        standard_normal(np.random.RandomState(0), 3)
