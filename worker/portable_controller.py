"""A swarmevo controller without swarmevo: load a ``swarmevo.controller/1`` artefact, drive robots with numpy.

This file is meant to be copied on its own (the api serves it at /api/v1/champions/controller.py): it imports
only numpy and the standard library. Given the observation matrix of SPEC §2 (one row per robot, the 20
columns named in ``OBSERVATION_NAMES``), ``Controller.act`` returns the wheel speeds (m/s), the gripper and
the subtask of every robot, as swarmevo's own controllers do (SPEC §3):

    >>> import json
    >>> from portable_controller import Controller
    >>> ctl = Controller(json.load(open("champion.json")), n_robots=30)
    >>> wheels, gripper, subtask = ctl.act(obs)      # obs: (30, 20); subtask 0/1/2, or 3 for a single network

Each network is an Elman network: h_t = tanh(b_h + W_in·x_t + W_rec·h_{t−1}), y_t = tanh(b_out + W_out·h_t),
summed term by term in that order with swarmevo's own tanh, so the results equal swarmevo's to the bit on any
CPU. A composite's arbitrator sees the counts and its own outputs at t−1 and picks, per robot, the child of
its highest output; a network runs (and its hidden state advances) only for the robots it drives.
"""

from __future__ import annotations

import json

import numpy as np

FORMAT = "swarmevo.controller/1"
SENSORS = 2  # the SPEC version of the observation this code reads
OBSERVATION_NAMES = (
    "ir0",
    "ir1",
    "ir2",
    "ir3",
    "ir4",
    "ir5",
    "ir6",
    "ir7",
    "robot_dist",
    "robot_bearing",
    "package_dist",
    "package_bearing",
    "resource_dist",
    "resource_bearing",
    "nest_bearing",
    "decomp_bearing",
    "holding",
    "n_resources",
    "n_packages",
    "n_robots",
)
SUBTASKS = ("exploration", "decomposition", "transportation")
SINGLE = 3  # the subtask label of a single network
MOTOR_SCALE = 5.0  # left = 5·y0, right = 5·y1


def tanh(x: np.ndarray) -> np.ndarray:
    """swarmevo's tanh (worker/fastmath.py), element-wise: exp(−2|x|) = (exp(−|x|/32))^64, the inner
    exp a degree-13 Taylor polynomial; the same IEEE operations in the same order, so the same bits."""
    a = np.abs(x)
    a = np.where(a < 19.5, a, 19.5)  # beyond 19.5, (1 − e)/(1 + e) rounds to exactly 1
    y = a * (-1.0 / 32.0)
    p = np.full_like(y, 1.0 / 6227020800.0)
    for c in (
        1.0 / 479001600.0,
        1.0 / 39916800.0,
        1.0 / 3628800.0,
        1.0 / 362880.0,
        1.0 / 40320.0,
        1.0 / 5040.0,
        1.0 / 720.0,
        1.0 / 120.0,
        1.0 / 24.0,
        1.0 / 6.0,
        0.5,
        1.0,
        1.0,
    ):
        p = p * y + c
    for _ in range(6):
        p = p * p
    t = (1.0 - p) / (1.0 + p)
    return np.where(x >= 0.0, t, -t)


class _Network:
    def __init__(self, doc: dict, n: int, children: list[_Network], grip: str, label: int) -> None:
        i, h, o = len(doc["inputs"]), int(doc["hidden"]), int(doc["outputs"])
        g = np.asarray(doc["genome"], dtype=np.float64)
        if g.shape != (h * i + h * h + h + o * h + o,):
            raise ValueError(
                f"a {doc['task']} network of {i}-{h}-{o} needs {h * i + h * h + h + o * h + o} genes, "
                f"the artefact has {g.size}"
            )
        parts = np.split(g, np.cumsum((h * i, h * h, h, o * h))[:4])
        self.w_in, self.w_rec = parts[0].reshape(h, i), parts[1].reshape(h, h)
        self.b_h, self.w_out, self.b_out = parts[2], parts[3].reshape(o, h), parts[4]
        own = {f"prev_out{k}": k for k in range(o)} if children else {}
        self.columns = [
            ("own", own[name]) if name in own else ("obs", OBSERVATION_NAMES.index(name)) for name in doc["inputs"]
        ]
        self.children, self.grip, self.label = children, grip, label
        self.hidden = np.zeros((h, n))
        self.out = np.zeros((o, n))

    def reset(self) -> None:
        self.hidden[:] = 0.0
        self.out[:] = 0.0

    def _layer(self, bias, weights, terms) -> np.ndarray:
        acc = np.broadcast_to(bias[:, None], (bias.size, terms.shape[1])).copy()
        for k in range(terms.shape[0]):  # term by term, in order: the same roundings as swarmevo's sums
            acc = acc + weights[:, k : k + 1] * terms[k]
        return tanh(acc)

    def step(self, obs: np.ndarray, active: np.ndarray, wheels, gripper, subtask) -> None:
        if not active.any():
            return  # a network nobody runs this step keeps its state
        x = np.stack([obs[:, c] if kind == "obs" else self.out[c] for kind, c in self.columns])
        hidden = self._layer(self.b_h, np.hstack([self.w_in, self.w_rec]), np.vstack([x, self.hidden]))
        self.hidden[:, active] = hidden[:, active]
        out = self._layer(self.b_out, self.w_out, self.hidden)
        self.out[:, active] = out[:, active]
        if self.children:
            # numpy's argmax: the first highest output, or the first NaN
            choice = np.argmax(self.out, axis=0)
            for k, child in enumerate(self.children):
                child.step(obs, active & (choice == k), wheels, gripper, subtask)
            return
        wheels[active, 0] = MOTOR_SCALE * self.out[0, active]
        wheels[active, 1] = MOTOR_SCALE * self.out[1, active]
        subtask[active] = self.label
        gripper[active] = (self.out[2, active] > 0.0) if self.grip == "output" else (self.grip == "on")


def _build(doc: dict, n: int, single: bool) -> _Network:
    if doc.get("format") != FORMAT:
        raise ValueError(f"not a {FORMAT} artefact (format {doc.get('format')!r})")
    if doc.get("sensors") != SENSORS:
        raise ValueError(f"evolved on the observation of SPEC v{doc.get('sensors', 1)}; this code reads v{SENSORS}")
    task = doc["task"]
    if doc["kind"] == "composite":
        children = [_build(c, n, single=False) for c in doc["children"]]
        return _Network(doc, n, children, "off", 0)
    if single:
        grip = {"single-a": "on", "single-b": "output"}.get(task, "off")
        return _Network(doc, n, [], grip, SUBTASKS.index(task) if task in SUBTASKS else SINGLE)
    label = SUBTASKS.index(task)
    return _Network(doc, n, [], "on" if task == "transportation" else "off", label)


class Controller:
    """The artefact ``doc`` (a parsed JSON document) driving ``n_robots`` robots."""

    def __init__(self, doc: dict | str, n_robots: int) -> None:
        doc = json.loads(doc) if isinstance(doc, str) else doc
        self.n = n_robots
        self._root = _build(doc, n_robots, single=doc["kind"] != "composite")
        self.wheels = np.zeros((n_robots, 2))
        self.gripper = np.zeros(n_robots, dtype=bool)
        self.subtask = np.zeros(n_robots, dtype=np.int64)

    def reset(self) -> None:
        """Zero every hidden state and last output, as at the start of an episode."""
        stack = [self._root]
        while stack:
            net = stack.pop()
            net.reset()
            stack += net.children

    def act(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(wheels n×2 in m/s, gripper n bool, subtask n int) for ``obs`` (n × 20, columns OBSERVATION_NAMES)."""
        obs = np.asarray(obs, dtype=np.float64)
        if obs.shape != (self.n, len(OBSERVATION_NAMES)):
            raise ValueError(f"expected observations of shape ({self.n}, {len(OBSERVATION_NAMES)}), got {obs.shape}")
        self._root.step(obs, np.ones(self.n, dtype=bool), self.wheels, self.gripper, self.subtask)
        return self.wheels, self.gripper, self.subtask
