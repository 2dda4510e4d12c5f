"""Request and response bodies, split per use (RunCreate, RunPublic, RunsPublic{data,count}, …)."""

from __future__ import annotations

from datetime import datetime
from typing import TYPE_CHECKING, Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, create_model, field_validator, model_validator

from services.analysis.grid import MAX_FAILURE_STEP, MAX_FAILURES, MAX_NOISE, MAX_OBJECTS, MAX_ROBOTS, MAX_VALUES
from services.analysis.spec import DEFAULT_LAYOUTS, DEFAULT_STEPS, MAX_CHAMPIONS, MAX_LAYOUTS, MAX_STEPS

# Limits on what one replay may ask the api to compute (a run's are services.run.presets.OVERRIDES).
from services.playback.jobs import MAX_REPLAY_STEPS, frames_error  # one bound for api and CLI
from services.run.presets import OVERRIDE_HELP, OVERRIDES, is_choice
from storage.door import DatabaseKind
from worker.names import Experiment, FinalFitness, PresetName

ExperimentLiteral = Literal[Experiment.COMPOSITE, Experiment.SINGLE_A, Experiment.SINGLE_B]
"""The built-in arms, as a request names them (a body's ``experiment``, a query's filter)."""
FitnessLiteral = Literal[FinalFitness.F1, FinalFitness.F2]


class _OverridesBase(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)  # no 0 for false, no "3" for 3

    def given(self) -> dict:
        return {k: v for k, v in self.model_dump().items() if v is not None}


def _override_field(name: str, bounds) -> tuple[Any, Any]:
    help_ = OVERRIDE_HELP.get(name)
    if bounds is None:
        return bool | None, Field(default=None, description=help_)
    if is_choice(bounds):
        return Literal[bounds] | None, Field(default=None, description=help_)
    low, high = bounds
    if isinstance(low, float):
        return float | None, Field(default=None, ge=low, le=high, allow_inf_nan=False, description=help_)
    return int | None, Field(default=None, ge=low, le=high, description=help_)


# The preset overrides of services.run.presets, with their bounds, as a request body: a model made from
# the table, which a type checker cannot read, so it sees the base class.
if TYPE_CHECKING:
    Overrides = _OverridesBase
else:
    Overrides = create_model(
        "Overrides",
        __base__=_OverridesBase,
        **{name: _override_field(name, bounds) for name, bounds in OVERRIDES.items()},
    )


class RunCreate(BaseModel):
    """A built-in arm (``experiment`` and ``fitness``), or an experiment document (``document``, format
    swarmevo.experiment/1, schema at /schemas/experiment); a bare document as the whole body is read as
    ``{"document": …}``. ``preset`` and ``seed`` default to the document's, or to smoke and 0."""

    model_config = ConfigDict(extra="forbid", strict=True)  # no 0 for false, no "3" for 3
    experiment: ExperimentLiteral | None = None
    fitness: FitnessLiteral | None = None
    document: dict | None = None
    preset: Literal[PresetName.SMOKE, PresetName.SMALL, PresetName.PAPER] | None = None
    seed: int | None = Field(default=None, ge=0, lt=2**63)
    name: str | None = Field(default=None, min_length=1, max_length=200)
    overrides: Overrides = Field(default_factory=Overrides)

    @model_validator(mode="before")
    @classmethod
    def _bare_document(cls, data):
        if isinstance(data, dict) and "format" in data:
            return {"document": data}
        return data

    @model_validator(mode="after")
    def _one_form(self):
        if self.document is not None and (self.experiment is not None or self.fitness is not None):
            raise ValueError("give a document or experiment and fitness, not both: a document names its own")
        if self.document is None and (self.experiment is None or self.fitness is None):
            raise ValueError("give experiment and fitness (a built-in arm) or document (an experiment document)")
        return self

    @field_validator("name")
    @classmethod
    def _printable(cls, v: str | None) -> str | None:
        if v is not None and not v.isprintable():
            raise ValueError("must be printable text")
        return v


class RunPublic(BaseModel):
    id: str
    name: str
    experiment: str
    fitness: str
    preset: str
    seed: int
    overrides: dict
    status: str
    reason: str | None
    cancel_requested: bool
    stage: str | None
    generation: int
    generations_total: int
    evaluations_done: int
    best_fitness: float | None
    mean_fitness: float | None
    evals_per_second: float | None
    world_steps_done: int
    world_steps_total: int
    eta_seconds: float | None
    world_steps_per_second: float | None = None
    """World steps done per second of the run's own time (from its first claim), on this service's workers."""
    reference: dict | None = None
    """Set for the finished run that holds an imported reference champion (``swarmevo champions import``)."""
    document: dict | None = None
    """The experiment document the run was submitted as, verbatim (None for a built-in arm); given by
    ``GET /runs/{id}`` only."""
    document_sha256: str | None = None
    """SHA-256 of the document's canonical JSON (sorted keys, no spaces), as its champions record it."""
    cached_stages: dict[str, str] | None = None
    """Stage → the run it was copied from by the stage cache, for the stages this run did not evolve itself;
    given by ``GET /runs/{id}`` only ({} when none)."""
    lease_owner: str | None
    lease_fresh: bool | None
    """True while a coordinator's lease is unexpired."""
    heartbeat_age_seconds: float | None
    created_at: datetime
    updated_at: datetime


class RunsPublic(BaseModel):
    data: list[RunPublic]
    count: int


class GenerationPublic(BaseModel):
    seq: int
    stage: str
    index: int
    best: float | None
    mean: float | None
    median: float | None
    worst: float | None
    best_so_far: float | None
    sigma_mean: float | None
    evaluations: int
    failed: int
    seconds: float
    committed_at: datetime


class GenerationsPublic(BaseModel):
    data: list[GenerationPublic]
    count: int


class ChampionPublic(BaseModel):
    id: int
    run_id: str
    stage: str = Field(deprecated=True, description="The same as task (kept for clients of 0.1); use task.")
    task: str
    """What the champion does: a subtask, the arbitrator (allocation) or a single network (the ?task= filter)."""
    experiment: str
    fitness: str
    """The run's final fitness (F1 or F2); the stage's own is fitness_function."""
    fitness_function: str
    """What the stage was trained on (F_ex, F_de, F_tr, or the run's F1/F2)."""
    heldout_fitness: float
    heldout: dict
    artefact_url: str
    created_at: datetime
    reference: dict | None = None
    """Set for a reference champion imported from elsewhere (``swarmevo champions import``): its file, preset,
    trial of how many trials, and report; None for a champion evolved in this database."""


class PresetCost(BaseModel):
    preset: str
    world_steps: dict[str, int]
    """World steps of one trial of each experiment (the same for F1 and F2), training and held-out selection."""
    roles: dict[str, dict[str, int]]
    """Each role's μ, λ, generations, episodes, held-out layouts and steps: subtasks, allocation, single."""
    common_layouts: bool
    collision_weight: float | None
    """None: 1/N, collisions per robot."""
    strategy: str
    sigma0: dict[str, float]
    """The initial step size of each strategy."""
    sigma_bounds: list[float]


class ChampionsPublic(BaseModel):
    data: list[ChampionPublic]
    count: int


class ReplayCreate(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)  # no 0 for false, no "3" for 3
    seed: int = Field(ge=0, lt=2**63)
    steps: int | None = Field(default=None, ge=1, le=MAX_REPLAY_STEPS)
    """Default: the champion's own episode length (at most 6000)."""
    every: int = Field(default=20, ge=1, le=1000)

    @model_validator(mode="after")
    def _bounded_frames(self):
        error = frames_error(self.steps or MAX_REPLAY_STEPS, self.every)
        if error:
            raise ValueError(f"every: {error}")
        return self


class ReplayPublic(BaseModel):
    champion_id: int
    seed: int
    steps: int
    metrics: dict
    trajectory: dict


class Names(BaseModel):
    experiments: list[str]
    fitness: list[str]
    presets: list[str]
    tasks: list[str]
    statuses: list[str]
    strategies: list[str]


class Health(BaseModel):
    status: Literal["ok"]
    database: DatabaseKind
    """The kind of database; never its path."""
    schema_revision: str


class Problem(BaseModel):
    detail: str


Responses = dict[int | str, dict[str, Any]]
"""A route's documented answers besides its own (FastAPI's ``responses``)."""


def binary(*media_types: str) -> dict[str, Any]:
    """An answer's ``content`` in bytes (an image, a video): OpenAPI's binary string, so that generated
    clients hand back the bytes instead of dropping the body."""
    return {t: {"schema": {"type": "string", "format": "binary"}} for t in media_types}


def text(*media_types: str) -> dict[str, Any]:
    """An answer's ``content`` as text (CSV, Python source, Prometheus, Server-Sent Events)."""
    return {t: {"schema": {"type": "string"}} for t in media_types}


UNAUTHORIZED: Responses = {401: {"model": Problem, "description": "Missing or wrong bearer token"}}
NOT_FOUND: Responses = {404: {"model": Problem, "description": "No such run or champion"}}
UNAVAILABLE: Responses = {503: {"model": Problem, "description": "The database is unavailable"}}
STREAMS_FULL: Responses = {
    503: {"model": Problem, "description": "As many event streams are open as the server keeps; see Retry-After"}
}
CONFLICT: Responses = {
    409: {
        "model": Problem,
        "description": "The stored champion cannot be replayed: evolved under "
        "SPEC v1, a malformed artefact, or its exploration champion missing",
    }
}
BAD_BODY: Responses = {400: {"model": Problem, "description": "The body is not readable JSON (e.g. not UTF-8)"}}
GUARDED: Responses = {
    400: {
        "model": Problem,
        "description": "An unreadable body, or a Host that is not loopback on a server without a token",
    },
    413: {"model": Problem, "description": "The body is larger than SWARMEVO_MAX_BODY_BYTES"},
    503: {
        "model": Problem,
        "description": "The database is unavailable (e.g. locked by another process); see Retry-After",
    },
}
"""What api/guards.py may answer to any request, before a route sees it."""
NOT_JSON: Responses = {
    415: {"model": Problem, "description": "A mutating request without Content-Type: application/json"}
}


class GridCreate(BaseModel):
    """The conditions of an analysis (SPEC §10); each list a dimension of the cross product."""

    model_config = ConfigDict(extra="forbid", strict=True)
    robots: list[Annotated[int, Field(ge=1, le=MAX_ROBOTS)]] = Field(
        default_factory=list, max_length=MAX_VALUES, description="swarm sizes; empty: each champion's own"
    )
    arena: Literal["same", "scaled"] = "same"
    failures: list[Annotated[int, Field(ge=0, le=MAX_FAILURES)]] = Field(
        default_factory=lambda: [0], min_length=1, max_length=MAX_VALUES
    )
    failure_step: int = Field(default=0, ge=0, le=MAX_FAILURE_STEP)
    failures_first: bool = False
    sensor_noise: list[Annotated[float, Field(ge=0, le=MAX_NOISE, allow_inf_nan=False)]] = Field(
        default_factory=lambda: [0.0], min_length=1, max_length=MAX_VALUES
    )
    actuator_noise: list[Annotated[float, Field(ge=0, le=MAX_NOISE, allow_inf_nan=False)]] = Field(
        default_factory=lambda: [0.0], min_length=1, max_length=MAX_VALUES
    )
    objects: list[Annotated[list[Annotated[int, Field(ge=0, le=MAX_OBJECTS)]], Field(min_length=2, max_length=2)]] = (
        Field(
            default_factory=list,
            max_length=MAX_VALUES,
            description="[resources, packages] pairs; empty: each champion's own",
        )
    )


class AnalysisCreate(BaseModel):
    """Stored champions (by id) × a grid of conditions × layouts; bounded like a run."""

    model_config = ConfigDict(extra="forbid", strict=True)
    champions: list[Annotated[int, Field(ge=1, le=2**63 - 1)]] = Field(
        min_length=1, max_length=MAX_CHAMPIONS, description="champion ids"
    )
    grid: GridCreate = Field(default_factory=GridCreate)
    layouts: int = Field(default=DEFAULT_LAYOUTS, ge=1, le=MAX_LAYOUTS)
    layout_seed: int | None = Field(default=None, ge=0, lt=2**63)
    steps: int = Field(default=DEFAULT_STEPS, ge=1, le=MAX_STEPS)
    name: str | None = Field(default=None, min_length=1, max_length=200)


class AnalysisPublic(BaseModel):
    id: str
    name: str
    status: str
    reason: str | None = None
    created_at: datetime
    started_at: datetime | None = None
    cancel_requested: bool
    cells_done: int
    cells_total: int
    world_steps_done: int
    world_steps_total: int
    spec: dict
    summary: dict | None = None
    """The table (services/analysis/summary.py) once the analysis has succeeded."""
    plots: list[str] = Field(default_factory=list, description="URLs of the plots, one per varied dimension")


class AnalysesPublic(BaseModel):
    data: list[AnalysisPublic]
    count: int
