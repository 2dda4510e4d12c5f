"""An analysis as a frozen value: its champions (each an artefact, by its document's sha256), the grid of
conditions, the layouts and the episode length; and the cells it evaluates, each one champion on all the
layouts under one condition.

Its stored form (``stored``) names the champions by sha256 and keeps their documents in the artefacts
table, so an analysis resumes, and reports, from the database alone.
"""

from __future__ import annotations

import hashlib
import math
import re
from dataclasses import dataclass, replace
from functools import cached_property

from services.analysis.grid import Condition, Grid
from worker.controllers import artefact as artefacts
from worker.controllers.artefact import Artefact, evolved_world
from worker.errors import ConfigError
from worker.fitness import fitness_function
from worker.names import FinalFitness
from worker.seeding import generator
from worker.sim.config import WorldConfig
from worker.sim.layout import PlacementError, sample_layout

ANALYSIS_SEED = 1_732_050
"""The default layouts of an analysis: drawn from a seed of their own (√3), apart from the comparison's
tuning (1 618 033) and report (1 414 213, 2 718 281) layouts."""
DEFAULT_LAYOUTS = 20
DEFAULT_STEPS = 6000  # the paper's M for the full task
MAX_LAYOUTS = 1000
MAX_STEPS = 100_000
MAX_CHAMPIONS = 20
LABEL = re.compile(r"[A-Za-z0-9][A-Za-z0-9._+=-]{0,63}")


@dataclass(frozen=True)
class Champion:
    """One champion of an analysis: a label for tables and plots, and its artefact document."""

    label: str
    document: str
    champion_id: int | None = None
    """Its id in the service's champions, when it came from there."""

    @cached_property
    def sha256(self) -> str:
        return hashlib.sha256(self.document.encode()).hexdigest()

    @cached_property
    def artefact(self) -> Artefact:
        return artefacts.loads(self.document)

    @cached_property
    def base(self) -> WorldConfig:
        """The world it was evolved in: its own condition, which the others are compared with."""
        return evolved_world(self.artefact)

    @property
    def fitness(self) -> str:
        """The fitness its episodes are scored with: the one it was selected on, else F2."""
        name = self.artefact.provenance.get("fitness_function")
        try:
            fitness_function(name, None, self.base.n_robots)
        except (ValueError, TypeError, AttributeError):
            return FinalFitness.F2
        return name


@dataclass(frozen=True)
class Cell:
    champion: int
    condition: Condition
    world: WorldConfig


@dataclass(frozen=True)
class AnalysisSpec:
    champions: tuple[Champion, ...]
    grid: Grid
    layouts: int = DEFAULT_LAYOUTS
    layout_seed: int = ANALYSIS_SEED
    steps: int = DEFAULT_STEPS

    def __post_init__(self) -> None:
        if not 1 <= len(self.champions) <= MAX_CHAMPIONS:
            raise ConfigError(
                "champions", f"an analysis takes 1 to {MAX_CHAMPIONS} champions, got {len(self.champions)}"
            )
        labels = [c.label for c in self.champions]
        for label in labels:
            if not LABEL.fullmatch(label):
                raise ConfigError(
                    "champions",
                    f"label {label!r} must be 1 to 64 letters, digits, '.', '_', '+', "
                    "'=' or '-', starting with a letter or digit",
                )
        if len(set(labels)) != len(labels):
            raise ConfigError("champions", f"two champions have the same label: {labels}")
        for name, value, hi in (
            ("layouts", self.layouts, MAX_LAYOUTS),
            ("steps", self.steps, MAX_STEPS),
            ("layout_seed", self.layout_seed, 2**63 - 1),
        ):
            lo = 0 if name == "layout_seed" else 1
            if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
                raise ConfigError(name, f"must be an integer in {lo}..{hi}, got {value!r}")
        for c in self.champions:
            try:
                _ = c.artefact, c.base  # each property reads and checks its file
            except artefacts.ArtefactError as exc:
                raise ConfigError("champions", f"{c.label}: {exc}") from None
        if self.grid.failure_step >= self.steps and any(self.grid.failures):
            raise ConfigError(
                "grid.failure_step",
                f"step {self.grid.failure_step} is past the episode's {self.steps} steps: no robot would fail",
            )

    def layout_seeds(self) -> list[int]:
        return [int(s) for s in generator(self.layout_seed).integers(0, 2**31, self.layouts)]

    @cached_property
    def cells(self) -> tuple[Cell, ...]:
        """Every (champion, condition), champions in order and each one's own condition first; a condition
        no world can hold (more failures than robots) is a ConfigError naming it."""
        return tuple(
            Cell(i, condition, self.grid.world(champion.base, condition))
            for i, champion in enumerate(self.champions)
            for condition in self.grid.conditions(champion.base)
        )

    def check_placement(self) -> None:
        """A ConfigError naming the first condition whose objects cannot be placed; each distinct arena and
        object count is tried once (the other conditions do not move anything)."""
        tried = set()
        for cell in self.cells:
            placed = replace(
                cell.world, failures=0, failure_step=0, failures_first=False, sensor_noise=0.0, actuator_noise=0.0
            )
            if placed in tried:
                continue
            tried.add(placed)
            try:
                sample_layout(placed, generator(0))
            except PlacementError as exc:
                raise ConfigError(
                    "grid",
                    f"condition {cell.condition.key}: the objects cannot be placed for "
                    f"{self.champions[cell.champion].label} ({exc.field}: {exc.message})",
                ) from None

    def cell_steps(self, cell: Cell) -> int:
        """World steps of one cell, counted in steps of the paper's 30 robots (a larger swarm's step costs
        more), as a run's are against the server's cap."""
        return math.ceil(self.layouts * self.steps * max(1.0, cell.world.n_robots / WorldConfig().n_robots))

    def world_steps(self) -> int:
        return sum(self.cell_steps(c) for c in self.cells)

    def stored(self) -> dict:
        """The JSON the database keeps (the documents go to its artefacts table, by sha256)."""
        return {
            "champions": [{"label": c.label, "sha256": c.sha256, "champion_id": c.champion_id} for c in self.champions],
            "grid": self.grid.as_dict(),
            "layouts": self.layouts,
            "layout_seed": self.layout_seed,
            "steps": self.steps,
        }

    def artefact_documents(self) -> dict[str, str]:
        return {c.sha256: c.document for c in self.champions}

    @classmethod
    def from_stored(cls, data: dict, artefact_of) -> AnalysisSpec:
        """The spec ``stored`` wrote; ``artefact_of(sha256)`` gives a document back."""
        champions = tuple(
            Champion(c["label"], artefact_of(c["sha256"]), c.get("champion_id")) for c in data["champions"]
        )
        return cls(champions, Grid.from_dict(data["grid"]), data["layouts"], data["layout_seed"], data["steps"])
