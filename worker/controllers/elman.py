"""Elman networks for a whole swarm at once (SPEC §3): the genome layout, and one network per call.

The swarm controllers run through ``program.py``, which compiles a whole tree into one call per step;
``SwarmElman``/``elman_forward`` stay as the plain reference it is tested against, bit for bit
(tests/worker/controllers/test_swarm.py).

``h_t = tanh(W_in x_t + W_rec h_{t−1} + b_h)``, ``y_t = tanh(W_out h_t + b_out)``, ``h_0 = 0``.
The genome layout is normative (it is also the artefact layout): W_in (H×I, row-major), W_rec (H×H),
b_h (H), W_out (O×H), b_out (O).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from worker.fastmath import tanh
from worker.jit import kernel


@dataclass(frozen=True)
class ElmanShape:
    n_inputs: int
    n_hidden: int
    n_outputs: int

    @property
    def n_genes(self) -> int:
        i, h, o = self.n_inputs, self.n_hidden, self.n_outputs
        return h * (i + h + 1) + o * (h + 1)


def split_genome(genome: np.ndarray, shape: ElmanShape) -> tuple[np.ndarray, ...]:
    """Views of (W_in, W_rec, b_h, W_out, b_out) into ``genome``, in the normative order."""
    i, h, o = shape.n_inputs, shape.n_hidden, shape.n_outputs
    if genome.shape != (shape.n_genes,):
        raise ValueError(f"genome has shape {genome.shape}, expected ({shape.n_genes},) for {shape}")
    sizes = (h * i, h * h, h, o * h, o)
    parts = np.split(genome, np.cumsum(sizes)[:-1])
    return (parts[0].reshape(h, i), parts[1].reshape(h, h), parts[2], parts[3].reshape(o, h), parts[4])


@kernel
def elman_forward(obs, cols, w_in, w_rec, b_h, w_out, b_out, hidden_t, active, out, x_t, acc):
    """One step for every robot whose ``active`` flag is set; the others keep their hidden state.

    Robots form the innermost loop (``hidden_t`` is H × n), so each weight multiplies a contiguous row
    of robots: the additions per unit keep their order, and the result does not depend on the batch.
    """
    n = obs.shape[0]
    n_h = w_in.shape[0]
    n_i = cols.shape[0]
    n_o = w_out.shape[0]
    for k in range(n_i):
        c = cols[k]
        for r in range(n):
            x_t[k, r] = obs[r, c]
    for j in range(n_h):
        b = b_h[j]
        for r in range(n):
            acc[j, r] = b
        for k in range(n_i):
            w = w_in[j, k]
            for r in range(n):
                acc[j, r] += w * x_t[k, r]
        for k in range(n_h):
            w = w_rec[j, k]
            for r in range(n):
                acc[j, r] += w * hidden_t[k, r]
    for j in range(n_h):
        for r in range(n):
            acc[j, r] = tanh(acc[j, r])  # unconditional, so the loop vectorises
        for r in range(n):
            if active[r]:
                hidden_t[j, r] = acc[j, r]
    for j in range(n_o):
        b = b_out[j]
        for r in range(n):
            acc[j, r] = b
        for k in range(n_h):
            w = w_out[j, k]
            for r in range(n):
                acc[j, r] += w * hidden_t[k, r]
        for r in range(n):
            acc[j, r] = tanh(acc[j, r])
        for r in range(n):
            if active[r]:
                out[r, j] = acc[j, r]


class SwarmElman:
    """One network's weights and the hidden state of each robot running it."""

    def __init__(self, genome: np.ndarray, shape: ElmanShape, input_columns: np.ndarray, n_robots: int) -> None:
        self.shape = shape
        self.genome = np.ascontiguousarray(genome, dtype=np.float64)
        self._w = tuple(np.ascontiguousarray(p) for p in split_genome(self.genome, shape))
        self.cols = np.ascontiguousarray(input_columns, dtype=np.int64)
        if self.cols.shape != (shape.n_inputs,):
            raise ValueError(f"{len(self.cols)} input columns for a network with {shape.n_inputs} inputs")
        self.hidden_t = np.zeros((shape.n_hidden, n_robots))
        self.out = np.zeros((n_robots, shape.n_outputs))
        self._all = np.ones(n_robots, dtype=np.bool_)
        self._x_t = np.zeros((shape.n_inputs, n_robots))
        self._acc = np.zeros((max(shape.n_hidden, shape.n_outputs), n_robots))

    def reset(self) -> None:
        self.hidden_t[:] = 0.0
        self.out[:] = 0.0

    def forward(self, obs: np.ndarray, active: np.ndarray | None = None) -> np.ndarray:
        """Outputs (n_robots × O); rows of inactive robots keep their last values."""
        elman_forward(
            obs,
            self.cols,
            *self._w,
            self.hidden_t,
            self._all if active is None else active,
            self.out,
            self._x_t,
            self._acc,
        )
        return self.out
