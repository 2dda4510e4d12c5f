"""``evaluate(genomes, spec, seeds)``: the pure function every simulation worker runs.

The same genomes, spec and seeds give bit-identical results in any process, on any node, in any batch:
nothing here depends on global state, and the world is rebuilt from scratch for every episode.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from worker.controllers.artefact import Artefact
from worker.controllers.swarm import controller_from_artefact
from worker.episode import run_episode
from worker.fitness import fitness_function
from worker.protocols import NEEDS, STAGES, TrainedNode, candidate_artefact, node_candidate, node_protocol, protocol
from worker.sim.config import WorldConfig
from worker.sim.metrics import EpisodeResult
from worker.sim.world import World


@dataclass(frozen=True)
class EvalSpec:
    """What one evaluation needs besides the genome and the layout seeds."""

    stage: str
    fitness: str
    steps: int
    world: WorldConfig = field(default_factory=WorldConfig)
    frozen: tuple[tuple[str, Artefact], ...] = ()
    """Champions the stage's protocol runs beside its candidate, by stage name."""
    hidden: int | None = None
    """Hidden units of the candidate network; None: the SPEC §3 size."""
    collision_weight: float | None = None
    """w of F_ex = ΣP_s/M − w·C (worker/fitness.py); None: 1/N, collisions per robot (SPEC v2). Only F_ex
    has a C term."""
    node: TrainedNode | None = None
    """A tree node read from an experiment document (its network, children and training as data); None for
    the paper's stages, whose protocols their names give."""
    champion: Artefact | None = None
    """A finished controller evaluated as it is (an analysis, services/analysis): it drives every robot,
    and each genome row, of width 0, stands for one evaluation of it."""

    def __post_init__(self) -> None:
        if self.champion is not None:
            fitness_function(self.fitness, self.collision_weight, self.world.n_robots)
            if self.steps < 1:
                raise ValueError(f"steps must be at least 1, got {self.steps}")
            return
        if self.node is not None:
            missing = set(self.node.needs) - dict(self.frozen).keys()
            if missing:
                raise ValueError(f"node {self.stage!r} needs the champions of {sorted(missing)}")
            fitness_function(self.fitness, self.collision_weight, self.world.n_robots)
            if self.steps < 1:
                raise ValueError(f"steps must be at least 1, got {self.steps}")
            return
        if self.stage not in STAGES:
            raise ValueError(f"stage must be one of {STAGES}, got {self.stage!r}")
        fitness_function(self.fitness, self.collision_weight, self.world.n_robots)  # validates name and weight
        if self.fitness != "F_ex" and self.collision_weight is not None:
            raise ValueError(f"collision_weight applies to F_ex only, not to {self.fitness}")
        if self.steps < 1:
            raise ValueError(f"steps must be at least 1, got {self.steps}")
        missing = set(NEEDS[self.stage]) - dict(self.frozen).keys()
        if missing:
            raise ValueError(f"stage {self.stage!r} needs the champions of {sorted(missing)}")


@dataclass(frozen=True)
class CandidateResult:
    fitness: float
    """Mean fitness over the episodes; NaN when the evaluation failed."""
    episode_fitness: tuple[float, ...]
    episodes: tuple[EpisodeResult, ...]
    error: str | None = None

    def mean_metrics(self) -> dict[str, float]:
        if not self.episodes:
            return {}
        keys = self.episodes[0].as_dict().keys()
        return {k: float(np.mean([e.as_dict()[k] for e in self.episodes])) for k in keys}


def evaluate(genomes: np.ndarray, spec: EvalSpec, seeds: np.ndarray) -> list[CandidateResult]:
    """Evaluate each row of ``genomes`` on the layouts of ``seeds``.

    ``seeds`` is (episodes,) when every candidate meets the same layouts (common random numbers), or
    (candidates, episodes). The fitness of a candidate is the mean over its episodes (SPEC §6).
    """
    genomes = np.asarray(genomes, dtype=np.float64)
    seeds = np.asarray(seeds, dtype=np.uint64)
    if genomes.ndim != 2:
        raise ValueError(f"genomes must be a 2-D array, got shape {genomes.shape}")
    per_candidate = seeds if seeds.ndim == 2 else np.broadcast_to(seeds, (len(genomes), len(seeds)))
    if per_candidate.shape[0] != len(genomes) or per_candidate.shape[1] < 1:
        raise ValueError(f"seeds of shape {seeds.shape} do not fit {len(genomes)} candidates")
    frozen = dict(spec.frozen)
    world = World(spec.world)
    score = fitness_function(spec.fitness, spec.collision_weight, spec.world.n_robots)
    champion = None
    if spec.champion is not None:
        if genomes.shape[1] != 0:
            raise ValueError(f"a champion's evaluation takes genome rows of width 0, got {genomes.shape[1]}")
        champion = controller_from_artefact(spec.champion, spec.world.n_robots)  # reset by every episode
    out = []
    for genome, row in zip(genomes, per_candidate):
        if champion is not None:
            controller = champion
        elif spec.node is not None:
            candidate = node_candidate(spec.node, genome, 0.05, frozen)
            controller = node_protocol(spec.node, candidate, frozen, spec.world.n_robots)
        else:
            candidate = candidate_artefact(spec.stage, genome, 0.05, frozen, spec.hidden)
            controller = protocol(spec.stage, candidate, frozen, spec.world.n_robots)
        episodes = tuple(run_episode(world, controller, int(s), spec.steps) for s in row)
        values = tuple(float(score(e)) for e in episodes)
        mean = float(np.mean(values))
        out.append(CandidateResult(mean if math.isfinite(mean) else math.nan, values, episodes))
    return out


def merge(parts: list[CandidateResult]) -> CandidateResult:
    """One candidate's result from the results of its episodes evaluated in parts, given in episode order:
    bit for bit what ``evaluate`` gives for all episodes at once (each episode is independent, and the
    fitness is the same mean over the same values)."""
    if len(parts) == 1:
        return parts[0]
    for p in parts:
        if p.error is not None or not p.episodes:
            return CandidateResult(math.nan, (), (), error=p.error or "an episode part came back empty")
    values = tuple(v for p in parts for v in p.episode_fitness)
    mean = float(np.mean(values))
    return CandidateResult(
        mean if math.isfinite(mean) else math.nan, values, tuple(e for p in parts for e in p.episodes)
    )
