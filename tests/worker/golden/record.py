"""Golden episodes: complete metrics and a hash of every step, recorded once, so that a speed change can
prove it changed not one bit (``python -m tests.worker.golden.record`` rewrites the file; only a change
that means to alter behaviour may do that, and its commit says why).

Each case runs one controller family on 10 layout seeds. The hash covers, at every step, the observation
the controller read, what it commanded, and the positions of every robot, resource and package.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np

from worker.controllers.artefact import composite_artefact, elman_artefact
from worker.controllers.elman import ElmanShape
from worker.controllers.swarm import SingleController, TreeController
from worker.controllers.tasks import TASKS, allocation_inputs
from worker.episode import ScriptedController, run_episode
from worker.protocols import RuleAllocation, RuleProtocol
from worker.seeding import generator
from worker.sim.world import World

PATH = Path(__file__).with_name("episodes.json")
SEEDS = tuple(range(100, 110))
GENOME_SEED = 777


def _net(task: str, k: int):
    spec = TASKS[task]
    n = ElmanShape(len(spec.inputs), spec.hidden, spec.outputs).n_genes
    return elman_artefact(task, generator(GENOME_SEED, k).uniform(-1.0, 1.0, n), 0.05)


def _composite():
    leaves = [_net("exploration", 1), _net("decomposition", 2), _net("transportation", 3)]
    n = ElmanShape(len(allocation_inputs(3)), 10, 3).n_genes
    return composite_artefact(generator(GENOME_SEED, 4).uniform(-1.0, 1.0, n), 0.05, leaves)


# name → (steps, controller factory(world, seed))
CASES = {
    "scripted": (3000, lambda w, s: ScriptedController(w, s)),
    "composite": (1000, lambda w, s: TreeController(_composite(), w.config.n_robots)),
    "single-b": (1000, lambda w, s: SingleController(_net("single-b", 5), w.config.n_robots)),
    "transportation-protocol": (
        1000,
        lambda w, s: RuleProtocol(
            "transportation", _net("transportation", 3), _net("exploration", 1), w.config.n_robots
        ),
    ),
    "rule-allocation": (1000, lambda w, s: RuleAllocation(_composite(), w.config.n_robots)),
}


class _Hashing:
    """Wraps a controller; hashes what it reads and commands and where everything is, every step."""

    def __init__(self, inner, world: World) -> None:
        self.inner, self.world, self.digest = inner, world, hashlib.sha256()

    def reset(self) -> None:
        self.inner.reset()

    def act(self, obs):
        w = self.world
        for a in (obs, w.robot_pos, w.robot_angle, w.res_pos, w.res_state, w.pkg_pos, w.pkg_angle, w.holding):
            self.digest.update(np.ascontiguousarray(a).tobytes())
        wheels, gripper, subtask = self.inner.act(obs)
        for a in (wheels, gripper, subtask):
            self.digest.update(np.ascontiguousarray(a).tobytes())
        return wheels, gripper, subtask


def run_case(name: str, seeds: tuple[int, ...] = SEEDS, fused: bool = True) -> list[dict]:
    """The case's episodes; ``fused=False``: each step taken part by part (``World.fused``)."""
    steps, make = CASES[name]
    world = World()
    world.fused = fused
    out = []
    for seed in seeds:
        ctl = _Hashing(make(world, seed), world)
        result = run_episode(world, ctl, seed, steps)
        out.append({"seed": seed, "metrics": result.as_dict(), "sha256": ctl.digest.hexdigest()})
    return out


def record() -> dict:
    return {name: run_case(name) for name in CASES}


if __name__ == "__main__":
    PATH.write_text(json.dumps(record(), indent=1, sort_keys=True) + "\n")
    print(f"wrote {PATH}")
