"""One episode from the command line: a controller artefact or the scripted policy, optionally recorded."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from worker.controllers import artefact as artefacts
from worker.controllers.swarm import controller_from_artefact
from worker.episode import ScriptedController, run_episode
from worker.errors import ArtefactError
from worker.names import Stage
from worker.sim.config import WorldConfig
from worker.sim.metrics import EpisodeResult
from worker.sim.trajectory import Trajectory
from worker.sim.world import World

SUBCONTROLLER_STEPS = 3000
FULL_TASK_STEPS = 6000  # M for allocation and the single controllers (SPEC §1)


@dataclass(frozen=True)
class EpisodeRequest:
    seed: int
    steps: int | None = None
    controller: Path | None = None
    """An artefact file; None runs the scripted reference policy."""
    record_every: int = 0
    """Record a trajectory frame every this many steps; 0 records nothing."""


def default_steps(task: str | None) -> int:
    return (
        SUBCONTROLLER_STEPS
        if task in (Stage.EXPLORATION, Stage.DECOMPOSITION, Stage.TRANSPORTATION)
        else FULL_TASK_STEPS
    )


def simulate(request: EpisodeRequest, config: WorldConfig | None = None) -> tuple[EpisodeResult, Trajectory | None]:
    """Run one episode. Raises ArtefactError for a bad controller file, ValueError for bad numbers."""
    if request.seed < 0:
        raise ValueError(f"--seed must be a non-negative integer, got {request.seed}")
    art = artefacts.load(request.controller) if request.controller is not None else None
    # a champion plays back in the world it was evolved in, unless the caller names another
    world = World(config if config is not None or art is None else artefacts.evolved_world(art))
    if art is None:
        task = None
        controller = ScriptedController(world, request.seed)
    else:
        task = art.task
        try:
            controller = controller_from_artefact(art, world.config.n_robots)
        except ValueError as exc:
            raise ArtefactError("task", str(exc)) from None
    steps = request.steps if request.steps is not None else default_steps(task)
    if steps < 1:
        raise ValueError(f"--steps must be at least 1, got {steps}")
    trajectory = Trajectory(world.config, request.record_every) if request.record_every > 0 else None
    return run_episode(world, controller, request.seed, steps, trajectory), trajectory
