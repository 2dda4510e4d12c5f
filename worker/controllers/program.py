"""A whole swarm controller as one compiled call per step: a tree of nodes flattened in pre-order.

Every controller of SPEC §3–4 is such a tree. A leaf is an Elman network that drives its robots; an
arbitrator is an Elman network whose highest output picks the child (paper Sect. 3.2); a rule node picks
the child from the counts (the training protocols of SPEC §4 and the rule allocation). A node runs for
the robots its parent handed it; a network's hidden state advances only for those (SPEC §3). A single
network is a tree of one leaf.

Results equal the per-network reference (``worker.controllers.elman.elman_forward``) to the bit: each
robot's sums are formed in the same order (bias, then inputs, then the recurrent terms, one after the
other). Only the loop shape differs: robots are the SIMD lanes, padded to a multiple of eight, and four
terms are added per pass over a row, so the row is loaded and stored a quarter as often.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import types
from numba.experimental import structref

from worker.controllers.elman import ElmanShape, split_genome
from worker.fastmath import tanh
from worker.jit import kernel
from worker.sim import observation as ob
from worker.sim.borrowed import borrowed
from worker.wide_vectors import prefer_wide_vectors

LANES = 8
"""Robots are padded to a multiple of this, so no row ends in a scalar remainder; 8 doubles fill a 64-byte
cache line, so in the arrays that ``_aligned_zeros`` makes every row starts on a line and no vector load
spans two (which cost the forward pass about 7 % at 300 robots on a Zen 5 core)."""
WIDE_FROM = 100
"""From this swarm size on, the forward pass runs in 512-bit lanes (``run_program_wide``). Below it they
cost more than they save: on an AVX-512 Xeon the core's clock drops while it runs them, and the physics
after them pays too (30 robots: the whole step 34.8 µs narrow, 36.6 wide; 100 robots: 120 against 117)."""
MOTOR_SCALE = 5.0  # left = 5·y0, right = 5·y1 (SPEC §3)

# Node kinds.
LEAF, ARBITRATOR, RULE = 0, 1, 2
# Gripper of a leaf's robots: off, on, or on while the network's third output is positive (SingleB).
GRIP_OFF, GRIP_ON, GRIP_OUTPUT = 0, 1, 2
# Rules (SPEC §4): child 0 where the rule holds, else child 1; the allocation rule picks among three.
RULE_PACKAGE_IN_VIEW, RULE_RESOURCE_AT_HAND, RULE_ALLOCATION, RULE_OBJECT_IN_VIEW = 0, 1, 2, 3
"""RULE_OBJECT_IN_VIEW: a package in view, or a resource held or in view (an inner arbitrator over the
decomposition and transportation leaves is trained where either holds)."""

# Columns of the node table.
(T_KIND, T_INPUTS, T_HIDDEN, T_OUTPUTS, T_WEIGHTS, T_STATE, T_COLS, T_PARENT, T_INDEX, T_LABEL, T_GRIP, T_RULE) = range(
    12
)
N_TABLE = 12


@dataclass(frozen=True)
class Node:
    """One node before flattening. ``genome``/``shape``/``cols`` for networks; ``children`` for inner nodes."""

    kind: int
    children: tuple[Node, ...] = ()
    genome: np.ndarray | None = None
    shape: ElmanShape | None = None
    cols: np.ndarray | None = None
    """Observation columns the network reads; N_OBS + k is the arbitrator's own output k at t−1."""
    label: int = 0
    grip: int = GRIP_OFF
    rule: int = 0


class Program:
    """The flattened tree, its weights and the state of every network, ready for ``run``."""

    def __init__(self, root: Node, n_robots: int) -> None:
        nodes: list[tuple[Node, int, int]] = []  # pre-order, with (parent, index among its siblings)

        def visit(node: Node, parent: int, index: int) -> None:
            nodes.append((node, parent, index))
            me = len(nodes) - 1
            for k, child in enumerate(node.children):
                visit(child, me, k)

        visit(root, -1, 0)
        self.n = n_robots
        self.pad = -(-n_robots // LANES) * LANES
        table = np.zeros((len(nodes), N_TABLE), dtype=np.int64)
        weights: list[np.ndarray] = []
        cols: list[np.ndarray] = []
        w_used = s_used = c_used = 0
        most_inputs = most_rows = 1
        for q, (node, parent, index) in enumerate(nodes):
            t = table[q]
            t[T_KIND], t[T_PARENT], t[T_INDEX] = node.kind, parent, index
            t[T_LABEL], t[T_GRIP], t[T_RULE] = node.label, node.grip, node.rule
            if node.kind == RULE:
                continue
            shape = node.shape
            w_in, w_rec, b_h, w_out, b_out = split_genome(np.asarray(node.genome, dtype=np.float64), shape)
            # [W_in | W_rec] side by side: one row per hidden unit, terms in the order they are summed
            packed = np.concatenate([np.hstack([w_in, w_rec]).ravel(), b_h, w_out.ravel(), b_out])
            t[T_INPUTS], t[T_HIDDEN], t[T_OUTPUTS] = shape.n_inputs, shape.n_hidden, shape.n_outputs
            t[T_WEIGHTS], t[T_STATE], t[T_COLS] = w_used, s_used, c_used
            weights.append(packed)
            cols.append(np.asarray(node.cols, dtype=np.int64))
            w_used += packed.size
            s_used += (shape.n_hidden + shape.n_outputs) * self.pad
            c_used += shape.n_inputs
            most_inputs = max(most_inputs, shape.n_inputs)
            most_rows = max(most_rows, shape.n_hidden, shape.n_outputs)
        self.table = table
        self.weights = np.concatenate(weights) if weights else np.zeros(1)
        self.cols = np.concatenate(cols) if cols else np.zeros(1, dtype=np.int64)
        self.state = _aligned_zeros((max(s_used, 1),))
        self.inputs = _aligned_zeros((most_inputs, self.pad))  # scratch: one network's inputs
        self.acc = _aligned_zeros((most_rows, self.pad))  # scratch: sums before the squashing
        self.active = np.zeros((len(nodes), self.pad), dtype=np.bool_)
        self.choice = np.zeros((len(nodes), self.pad), dtype=np.int64)
        self.wheels = np.zeros((n_robots, 2))
        self.gripper = np.zeros(n_robots, dtype=np.bool_)
        self.subtask = np.zeros(n_robots, dtype=np.int64)
        self.arrays = new_program_arrays(
            self.table,
            self.weights,
            self.cols,
            self.state,
            self.inputs,
            self.acc,
            self.active,
            self.choice,
            self.wheels,
            self.gripper,
            self.subtask,
        )
        """The same arrays as one struct, for a compiled loop that runs the program and the world together;
        it borrows them (``worker.sim.borrowed``), so the Program must outlive it."""

    def reset(self) -> None:
        self.state[:] = 0.0

    def hidden(self, q: int) -> np.ndarray:
        """Node q's hidden state, one column per robot (a view)."""
        t = self.table[q]
        return self.state[t[T_STATE] : t[T_STATE] + t[T_HIDDEN] * self.pad].reshape(t[T_HIDDEN], self.pad)[:, : self.n]

    def outputs(self, q: int) -> np.ndarray:
        """Node q's last outputs, one row per robot (a view)."""
        t = self.table[q]
        o = t[T_STATE] + t[T_HIDDEN] * self.pad
        return self.state[o : o + t[T_OUTPUTS] * self.pad].reshape(t[T_OUTPUTS], self.pad)[:, : self.n].T

    def run(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One step for the observation matrix ``obs``: (wheels, gripper, subtask), arrays of the program's own."""
        run_arrays(self.arrays, obs)
        return self.wheels, self.gripper, self.subtask


def _aligned_zeros(shape: tuple[int, ...]) -> np.ndarray:
    """Zeros of ``shape`` whose first element starts a 64-byte cache line (numpy aligns to 16 bytes)."""
    flat = int(np.prod(shape))
    raw = np.zeros(flat + 8)
    skip = (-raw.ctypes.data % 64) // 8
    return raw[skip : skip + flat].reshape(shape)


_I2 = types.int64[:, ::1]
_F2 = types.float64[:, ::1]


@structref.register
class ProgramArraysType(types.StructRef):
    pass


class ProgramArrays(structref.StructRefProxy):
    """A program's arrays as one struct (``Program.arrays``); read only by kernels."""


PROGRAM_ARRAYS = ProgramArraysType(
    (
        ("table", _I2),
        ("weights", types.float64[::1]),
        ("cols", types.int64[::1]),
        ("state", types.float64[::1]),
        ("inputs", _F2),
        ("acc", _F2),
        ("active", types.boolean[:, ::1]),
        ("choice", _I2),
        ("wheels", _F2),
        ("gripper", types.boolean[::1]),
        ("subtask", types.int64[::1]),
    )
)


@kernel
def new_program_arrays(table, weights, cols, state, inputs, acc, active, choice, wheels, gripper, subtask):
    p = structref.new(PROGRAM_ARRAYS)
    p.table = borrowed(table)  # the Program keeps the owners
    p.weights = borrowed(weights)
    p.cols = borrowed(cols)
    p.state = borrowed(state)
    p.inputs = borrowed(inputs)
    p.acc = borrowed(acc)
    p.active = borrowed(active)
    p.choice = borrowed(choice)
    p.wheels = borrowed(wheels)
    p.gripper = borrowed(gripper)
    p.subtask = borrowed(subtask)
    return p


structref.define_boxing(ProgramArraysType, ProgramArrays)


@kernel
def run_arrays(p, obs):
    """``run_program`` on a program's struct (``run_program_wide`` from ``WIDE_FROM`` robots on)."""
    if obs.shape[0] >= WIDE_FROM:
        run_program_wide(
            obs,
            p.table,
            p.weights,
            p.cols,
            p.state,
            p.inputs,
            p.acc,
            p.active,
            p.choice,
            p.wheels,
            p.gripper,
            p.subtask,
        )
    else:
        run_program(
            obs,
            p.table,
            p.weights,
            p.cols,
            p.state,
            p.inputs,
            p.acc,
            p.active,
            p.choice,
            p.wheels,
            p.gripper,
            p.subtask,
        )


@kernel(inline=True)
def _term(inputs, n_first, rest, k):
    """Term k's row of robots: ``inputs[k]`` for the first ``n_first`` terms, then ``rest[k − n_first]``."""
    return inputs[k] if k < n_first else rest[k - n_first]


@kernel(inline=True)
def _rows(acc, inputs, n_first, rest, w, first, n_rows, n_terms, stride, bias):
    """acc[j] = bias[j] + Σ_k w[first + j·stride + k]·x_k, summed term by term in k order, where x_k is
    ``_term(inputs, n_first, rest, k)``: a network's inputs, then its hidden state, each read where it is.

    Four terms per pass over the row: ``a + w0·x0 + w1·x1 + …`` is evaluated left to right, so every
    robot's sum is the same sequence of roundings as adding one term at a time.
    """
    pad = acc.shape[1]
    for j in range(n_rows):
        a = acc[j]
        b = w[bias + j]
        for r in range(pad):
            a[r] = b
        row = first + j * stride
        k = 0
        while k + 4 <= n_terms:
            w0 = w[row + k]
            w1 = w[row + k + 1]
            w2 = w[row + k + 2]
            w3 = w[row + k + 3]
            x0 = _term(inputs, n_first, rest, k)
            x1 = _term(inputs, n_first, rest, k + 1)
            x2 = _term(inputs, n_first, rest, k + 2)
            x3 = _term(inputs, n_first, rest, k + 3)
            for r in range(pad):
                a[r] = a[r] + w0 * x0[r] + w1 * x1[r] + w2 * x2[r] + w3 * x3[r]
            k += 4
        while k < n_terms:
            w0 = w[row + k]
            x0 = _term(inputs, n_first, rest, k)
            for r in range(pad):
                a[r] = a[r] + w0 * x0[r]
            k += 1


# Without reference counting: every array is borrowed from the caller, and each row view would otherwise cost
# an atomic increment and decrement (about 80 a step for a single network).
@kernel(nrt=False)
def run_program(obs, table, weights, cols, state, inputs, acc, active, choice, wheels, gripper, subtask):
    """One step of the whole tree for every robot: wheels, gripper and subtask of each robot."""
    _run_program(obs, table, weights, cols, state, inputs, acc, active, choice, wheels, gripper, subtask)


@kernel(nrt=False)
def run_program_wide(obs, table, weights, cols, state, inputs, acc, active, choice, wheels, gripper, subtask):
    """``run_program`` in 512-bit lanes where the CPU has them (``worker.wide_vectors``): the same bits."""
    prefer_wide_vectors()
    _run_program(obs, table, weights, cols, state, inputs, acc, active, choice, wheels, gripper, subtask)


@kernel(inline=True)
def _run_program(obs, table, weights, cols, state, inputs, acc, active, choice, wheels, gripper, subtask):
    n = obs.shape[0]
    pad = acc.shape[1]
    n_obs = obs.shape[1]
    for q in range(table.shape[0]):
        kind = table[q, T_KIND]
        parent = table[q, T_PARENT]
        act = active[q]
        if parent < 0:
            for r in range(n):
                act[r] = True
        else:
            idx = table[q, T_INDEX]
            up = active[parent]
            picked = choice[parent]
            for r in range(n):
                act[r] = up[r] and picked[r] == idx
        if kind == RULE:
            rule = table[q, T_RULE]
            pick = choice[q]
            for r in range(n):
                if rule == RULE_PACKAGE_IN_VIEW:
                    pick[r] = 0 if obs[r, ob.N_PACKAGES] > 0 else 1
                elif rule == RULE_RESOURCE_AT_HAND:
                    pick[r] = 0 if (obs[r, ob.HOLDING] > 0 or obs[r, ob.N_RESOURCES] > 0) else 1
                elif rule == RULE_OBJECT_IN_VIEW:
                    pick[r] = (
                        0 if (obs[r, ob.N_PACKAGES] > 0 or obs[r, ob.HOLDING] > 0 or obs[r, ob.N_RESOURCES] > 0) else 1
                    )
                else:  # the allocation rule from the counts: transportation, decomposition, exploration
                    if obs[r, ob.N_RESOURCES] > 0:
                        pick[r] = 2
                    elif obs[r, ob.N_PACKAGES] > 0:
                        pick[r] = 1
                    else:
                        pick[r] = 0
            continue
        any_active = False
        for r in range(n):
            if act[r]:
                any_active = True
                break
        if not any_active:
            continue  # a network nobody runs this step keeps its state untouched
        n_i = table[q, T_INPUTS]
        n_h = table[q, T_HIDDEN]
        n_o = table[q, T_OUTPUTS]
        w0 = table[q, T_WEIGHTS]
        s0 = table[q, T_STATE]
        c0 = table[q, T_COLS]
        hid = state[s0 : s0 + n_h * pad].reshape((n_h, pad))
        out = state[s0 + n_h * pad : s0 + (n_h + n_o) * pad].reshape((n_o, pad))
        # inputs: the observation columns (an arbitrator's own last outputs past N_OBS). h_{t−1} is read in
        # place, not copied beside them (every row is summed before the first is squashed into it): at 300
        # robots that is 49 KB less written each step, which the physics after it has in cache instead
        for k in range(n_i):
            c = cols[c0 + k]
            x = inputs[k]
            if c < n_obs:
                for r in range(n):
                    x[r] = obs[r, c]
            else:
                prev = out[c - n_obs]
                for r in range(n):
                    x[r] = prev[r]
        o_bh = w0 + n_h * (n_i + n_h)
        o_out = o_bh + n_h
        o_bo = o_out + n_o * n_h
        _rows(acc, inputs, n_i, hid, weights, w0, n_h, n_i + n_h, n_i + n_h, o_bh)
        for j in range(n_h):
            a = acc[j]
            h = hid[j]
            for r in range(pad):  # squashed into h where active (never a padding lane), a select: it vectorises
                t = tanh(a[r])
                h[r] = t if act[r] else h[r]
        _rows(acc, hid, n_h, hid, weights, o_out, n_o, n_h, n_h, o_bo)
        for j in range(n_o):
            a = acc[j]
            y = out[j]
            for r in range(pad):
                t = tanh(a[r])
                y[r] = t if act[r] else y[r]
        if kind == ARBITRATOR:
            pick = choice[q]
            for r in range(n):
                # numpy's argmax: the first highest output, or the first NaN
                best = out[0, r]
                bi = 0
                if best == best:
                    for k in range(1, n_o):
                        v = out[k, r]
                        if v != v:
                            bi = k
                            break
                        if v > best:
                            best = v
                            bi = k
                pick[r] = bi
        else:
            label = table[q, T_LABEL]
            grip = table[q, T_GRIP]
            for r in range(n):
                if act[r]:
                    wheels[r, 0] = MOTOR_SCALE * out[0, r]
                    wheels[r, 1] = MOTOR_SCALE * out[1, r]
                    subtask[r] = label
                    if grip == GRIP_OUTPUT:
                        gripper[r] = out[2, r] > 0.0
                    else:
                        gripper[r] = grip == GRIP_ON
