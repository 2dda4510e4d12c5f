"""Run one episode of a swarm controller in a world, optionally recording a trajectory."""

from __future__ import annotations

import numpy as np

from worker.controllers.swarm import ProgramController, SwarmController
from worker.episode_loop import run_program
from worker.seeding import POLICY_STREAM, generator
from worker.sim.metrics import EpisodeResult
from worker.sim.scripted import ScriptedPolicy
from worker.sim.trajectory import Trajectory
from worker.sim.world import World


def run_episode(
    world: World, controller: SwarmController, seed: int, steps: int, trajectory: Trajectory | None = None
) -> EpisodeResult:
    if steps < 1:
        raise ValueError(f"steps must be at least 1, got {steps}")
    obs = world.reset(seed)
    controller.reset()
    if trajectory is not None:
        # No controller has chosen a subtask before the first step; show everyone exploring.
        trajectory.record(world, np.zeros(world.config.n_robots, dtype=np.int64))
    if trajectory is None and isinstance(controller, ProgramController):
        run_program(world, controller.program, steps)  # the same steps, in one compiled loop
        return world.result()
    for _ in range(steps):
        wheels, gripper, subtask = controller.act(obs)
        obs = world.step(wheels, gripper, subtask)
        if trajectory is not None:
            trajectory.record(world, subtask)
    return world.result()


class ScriptedController:
    """The reference policy behind the SwarmController interface; its own stream of the episode seed."""

    def __init__(self, world: World, seed: int) -> None:
        self.world = world
        self.seed = seed
        self._policy: ScriptedPolicy | None = None

    def reset(self) -> None:
        self._policy = ScriptedPolicy(self.world, generator(self.seed, POLICY_STREAM))

    def act(self, obs):
        return self._policy.act(obs)


def run_scripted(world: World, seed: int, steps: int, trajectory: Trajectory | None = None) -> EpisodeResult:
    return run_episode(world, ScriptedController(world, seed), seed, steps, trajectory)
