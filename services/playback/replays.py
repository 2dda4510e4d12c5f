"""Replays of a stored champion on a chosen seed (for the api and the dashboard)."""

from __future__ import annotations

import threading
import time

from services.playback.jobs import PlaybackTimeout
from services.playback.simulation import default_steps
from worker.controllers import artefact as artefacts
from worker.controllers.swarm import controller_from_artefact
from worker.episode import run_episode
from worker.errors import ReplayError
from worker.names import Stage
from worker.protocols import RuleProtocol
from worker.sim.trajectory import Trajectory
from worker.sim.world import World

_lock = threading.Lock()  # one replay at a time per process: each is a full simulation on one core


class _Bounded(Trajectory):
    """A trajectory that stops its episode at ``deadline`` (time.monotonic), checked at every frame."""

    def __init__(self, config, every: int, deadline: float) -> None:
        super().__init__(config, every)
        self.deadline = deadline

    def record(self, world, subtask) -> None:
        super().record(world, subtask)
        if world.step_count % self.every == 0 and time.monotonic() > self.deadline:
            raise PlaybackTimeout(
                f"the replay was stopped at step {world.step_count}: it took longer than this "
                "server allows (SWARMEVO_PLAYBACK_TIME_LIMIT_SECONDS)"
            )


def replay(
    document: str,
    seed: int,
    steps: int | None = None,
    every: int = 20,
    explorer_document: str | None = None,
    deadline: float = float("inf"),
) -> tuple[int, dict, dict]:
    """Run the artefact ``document`` on ``seed``: (steps, metrics, trajectory as a dict)."""
    steps, result, trajectory = _episode(document, seed, steps, every, explorer_document, deadline)
    return steps, result.as_dict(), trajectory.as_dict()


def replay_video(
    document: str,
    seed: int,
    steps: int | None = None,
    every: int = 20,
    explorer_document: str | None = None,
    deadline: float = float("inf"),
) -> bytes:
    """The same episode as an MP4 video (services/playback/video.py)."""
    from services.playback.video import mp4_bytes

    return mp4_bytes(_episode(document, seed, steps, every, explorer_document, deadline)[2], deadline=deadline)


def _episode(document: str, seed: int, steps: int | None, every: int, explorer_document: str | None, deadline: float):
    """A decomposition or transportation champion replays inside its training protocol, beside the exploration
    champion of its run (``explorer_document``)."""
    art = artefacts.loads(document)
    steps = steps or int(art.provenance.get("steps") or default_steps(art.task))
    world = World(artefacts.evolved_world(art))  # where the champion was evolved
    n = world.config.n_robots
    if art.task in (Stage.DECOMPOSITION, Stage.TRANSPORTATION):
        if explorer_document is None:
            raise ReplayError(f"a {art.task} champion replays beside its run's exploration champion, which is missing")
        controller = RuleProtocol(art.task, art, artefacts.loads(explorer_document), n)
    else:
        controller = controller_from_artefact(art, n)
    trajectory = _Bounded(world.config, every, deadline)
    with _lock:
        result = run_episode(world, controller, seed, steps, trajectory)
    return steps, result, trajectory
