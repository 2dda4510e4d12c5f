"""What an evolution run is: the experiment, its fitness, preset, seed and overrides, and the stages
it expands to, with the keys from which every random draw of the run derives (SPEC §6)."""

from __future__ import annotations

import hashlib
from dataclasses import dataclass

import numpy as np

from services.es.strategy import DEFAULT_STRATEGY
from services.run.presets import Budget, Preset, check_sigma0, resolve
from worker.errors import ConfigError, shown
from worker.fitness import weighted_sum
from worker.names import Experiment, FinalFitness, Stage
from worker.protocols import NEEDS, STAGES, TrainedNode
from worker.seeding import derived_seed, generator
from worker.sim.config import WorldConfig

EXPERIMENTS = tuple(Experiment)
FINAL_FITNESS = tuple(FinalFitness)
STAGE_ID = {stage: i for i, stage in enumerate(STAGES)}
STAGE_FITNESS = {Stage.EXPLORATION: "F_ex", Stage.DECOMPOSITION: "F_de", Stage.TRANSPORTATION: "F_tr"}

# First element of every seed key, so the streams of one run can never coincide.
INIT, MUTATE, LAYOUT, HELDOUT = 0, 1, 2, 3


@dataclass(frozen=True)
class StagePlan:
    stage: str
    fitness: str
    budget: Budget
    steps: int
    needs: tuple[str, ...]
    common_layouts: bool
    collision_weight: float | None = None
    """w of F_ex; None for the default 1/N (SPEC v2), and for every stage that does not use F_ex."""
    strategy: str = DEFAULT_STRATEGY
    """The evolution strategy that evolves this stage (services/es)."""
    node: TrainedNode | None = None
    """A document's tree node beyond the paper's (its network, children and training as data); None for the
    paper's stages, whose names give their protocol (worker/protocols.py)."""
    sigma0: float | None = None
    """The initial step size asked for (the ``sigma0`` override); None: the strategy's own."""

    @property
    def key(self) -> int:
        """The stage's part of every seed key: the paper's stages by their place, another node by its name
        (from 64 on, so never one of theirs)."""
        if self.stage in STAGE_ID:
            return STAGE_ID[self.stage]
        return 64 + int.from_bytes(hashlib.sha256(self.stage.encode()).digest()[:4], "little")

    def generation_steps(self) -> int:
        """World steps of one generation: λ candidates × episodes × M."""
        return self.budget.lam * self.budget.episodes * self.steps

    def heldout_steps(self) -> int:
        """World steps of the held-out re-evaluation at the stage's end: μ parents and the best × layouts × M."""
        return (self.budget.mu + 1) * self.budget.heldout * self.steps

    def world_steps(self) -> int:
        return self.budget.generations * self.generation_steps() + self.heldout_steps()


@dataclass(frozen=True)
class ExperimentSpec:
    experiment: str
    fitness: str
    preset: str
    seed: int
    overrides: tuple[tuple[str, object], ...] = ()

    def __post_init__(self) -> None:
        if self.experiment not in EXPERIMENTS:
            raise ConfigError("experiment", f"must be one of {EXPERIMENTS}, got {shown(self.experiment)}")
        if self.fitness not in FINAL_FITNESS:
            raise ConfigError("fitness", f"must be one of {FINAL_FITNESS}, got {shown(self.fitness)}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or not 0 <= self.seed < 2**63:
            raise ConfigError("seed", f"must be a non-negative integer below 2**63, got {shown(self.seed)}")
        p = self.resolved()  # validates preset and overrides
        check_sigma0(p.sigma0, p.strategy)
        if p.f2_bootstrap is not None and self.fitness != FinalFitness.F2:
            raise ConfigError(
                "overrides.f2_bootstrap", f"only F2 has bootstrapping terms; this run's fitness is {self.fitness}"
            )
        budgets = (
            {"subtask": p.composite, Stage.ALLOCATION: p.allocation}
            if self.experiment == Experiment.COMPOSITE
            else {"single-network": p.single}
        )
        for label, b in budgets.items():
            if b.lam < b.mu:
                raise ConfigError(
                    "overrides.lam",
                    f"lam ({b.lam}) must be at least mu ({b.mu}) for the {label} "
                    f"stages of preset {self.preset!r}; set both",
                )

    @staticmethod
    def make(experiment: str, fitness: str, preset: str, seed: int, overrides: dict | None = None) -> ExperimentSpec:
        return ExperimentSpec(experiment, fitness, preset, seed, tuple(sorted((overrides or {}).items())))

    def resolved(self) -> Preset:
        return resolve(self.preset, dict(self.overrides))

    def final_fitness_function(self, p: Preset) -> str:
        """The top stage's fitness: the arm's F1 or F2, or F2 with the bootstrapping weight asked for, as the
        weighted sum it then is (worker/fitness.py: Σ in term order, so not F2's bits even at 0.1)."""
        if p.f2_bootstrap is None:
            return self.fitness
        return weighted_sum({"sum_d_ir": 1.0, "coverage": p.f2_bootstrap, "sum_d_rp": p.f2_bootstrap})

    @property
    def top_fitness(self) -> str:
        """What the run's top stage is scored on, and so what its champions are labelled with (F2, or the sum
        that F2 with another bootstrapping weight is: never ranked beside the paper's F2)."""
        return self.final_fitness_function(self.resolved())

    def stages(self) -> list[StagePlan]:
        p = self.resolved()
        top = self.final_fitness_function(p)
        if self.experiment == Experiment.COMPOSITE:
            plans = [
                StagePlan(
                    s,
                    STAGE_FITNESS[s],
                    p.composite,
                    p.steps_subtask,
                    NEEDS[s],
                    p.common_layouts,
                    p.collision_weight if STAGE_FITNESS[s] == "F_ex" else None,
                    p.strategy,
                    sigma0=p.sigma0,
                )
                for s in (Stage.EXPLORATION, Stage.DECOMPOSITION, Stage.TRANSPORTATION)
            ]
            plans.append(
                StagePlan(
                    Stage.ALLOCATION,
                    top,
                    p.allocation,
                    p.steps_full,
                    NEEDS[Stage.ALLOCATION],
                    p.common_layouts,
                    strategy=p.strategy,
                    sigma0=p.sigma0,
                )
            )
            return plans
        return [
            StagePlan(
                self.experiment, top, p.single, p.steps_full, (), p.common_layouts, strategy=p.strategy, sigma0=p.sigma0
            )
        ]

    @property
    def world(self) -> WorldConfig:
        """A built-in arm runs in the default world; a document (services/run/documents) names its own."""
        return WorldConfig()

    def world_steps(self) -> int:
        """World steps the whole run takes: training plus the held-out re-evaluation."""
        return sum(plan.world_steps() for plan in self.stages())

    def as_dict(self) -> dict:
        return {
            "experiment": self.experiment,
            "fitness": self.fitness,
            "preset": self.preset,
            "seed": self.seed,
            "overrides": dict(self.overrides),
        }

    def provenance(self) -> dict:
        """What a champion records of its run."""
        return self.as_dict()


def training_seeds(seed: int, plan: StagePlan, generation: int) -> np.ndarray:
    """Layout seeds of one generation: (episodes,) shared by all offspring, or (λ, episodes)."""
    b = plan.budget
    if plan.common_layouts:
        return np.array(
            [derived_seed(seed, LAYOUT, plan.key, generation, 0, e) for e in range(b.episodes)], dtype=np.uint64
        )
    return np.array(
        [[derived_seed(seed, LAYOUT, plan.key, generation, k, e) for e in range(b.episodes)] for k in range(b.lam)],
        dtype=np.uint64,
    )


def heldout_seeds(seed: int, plan: StagePlan) -> np.ndarray:
    return np.array([derived_seed(seed, HELDOUT, plan.key, e) for e in range(plan.budget.heldout)], dtype=np.uint64)


def es_generator(seed: int, plan: StagePlan, kind: int, generation: int = 0) -> np.random.Generator:
    return generator(seed, kind, plan.key, generation)
