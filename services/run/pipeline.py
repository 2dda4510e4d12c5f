"""Runs an experiment: each stage's ES loop, then its champion on held-out layouts (SPEC §6).

The composite pipeline is bottom-up (paper Sect. 3.2): exploration first, then decomposition and
transportation side by side (both only need the exploration champion), then the arbitrator over the
three frozen champions. A single-network experiment is one stage.
"""

from __future__ import annotations

import platform
import threading
import time
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait
from dataclasses import asdict, dataclass

import numba
import numpy as np
import pymunk

from services import es
from services.run.checkpoint import Checkpoint, NullCheckpoint
from services.run.evaluators import Evaluator
from services.run.experiment import INIT, MUTATE, ExperimentSpec, StagePlan, es_generator, heldout_seeds, training_seeds
from services.run.stage_cache import stage_key
from worker.controllers.artefact import Artefact, world_fields
from worker.controllers.elman import ElmanShape
from worker.controllers.tasks import TASKS, allocation_inputs
from worker.errors import ConfigError
from worker.evaluate import CandidateResult, EvalSpec
from worker.names import Stage
from worker.protocols import candidate_artefact, node_candidate
from worker.sim.config import WorldConfig
from worker.version import SWARMEVO_VERSION

SOFTWARE_VERSION = SWARMEVO_VERSION


@dataclass(frozen=True)
class GenerationRecord:
    stage: str
    generation: int
    generations: int
    best: float
    mean: float
    median: float
    worst: float
    best_so_far: float
    sigma_mean: float
    evaluations: int
    failed: int
    seconds: float

    @property
    def evals_per_second(self) -> float:
        return self.evaluations / self.seconds if self.seconds > 0 else 0.0

    def as_dict(self) -> dict:
        d = asdict(self)
        d["evals_per_second"] = round(self.evals_per_second, 3)
        return d


@dataclass(frozen=True)
class StageOutcome:
    stage: str
    champion: Artefact
    heldout: dict
    history: tuple[GenerationRecord, ...]


def software() -> dict:
    return {
        "swarmevo": SOFTWARE_VERSION,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "pymunk": pymunk.version,
        "numba": numba.__version__,
    }


def genome_length(stage: str | StagePlan) -> int:
    """Genes of a stage's candidate: a document's node by its own network, a paper stage by SPEC §3."""
    if isinstance(stage, StagePlan):
        if stage.node is not None:
            return stage.node.shape.n_genes
        stage = stage.stage
    if stage == Stage.ALLOCATION:
        return ElmanShape(len(allocation_inputs(3)), TASKS[Stage.ALLOCATION].hidden, 3).n_genes
    spec = TASKS[stage]
    return ElmanShape(len(spec.inputs), spec.hidden, spec.outputs).n_genes


def eval_spec(plan: StagePlan, frozen: dict[str, Artefact], world: WorldConfig) -> EvalSpec:
    return EvalSpec(
        plan.stage,
        plan.fitness,
        plan.steps,
        world,
        tuple((n, frozen[n]) for n in plan.needs),
        collision_weight=plan.collision_weight,
        node=plan.node,
    )


def _fitness(results: list[CandidateResult]) -> np.ndarray:
    return np.array([r.fitness for r in results], dtype=np.float64)


MAX_ATTEMPTS = 3
"""A failed evaluation is retried until it has been tried this often; then it stays failed (NaN)."""


def _evaluate_generation(evaluator, evaluation, genomes, seeds, known, max_attempts, on_results, stop=None):
    """Results for every offspring: those already known, the rest evaluated (failures retried)."""
    results = dict(known)
    for _ in range(max_attempts):
        todo = [
            i
            for i in range(len(genomes))
            if i not in results or (not np.isfinite(results[i][0].fitness) and results[i][1] < max_attempts)
        ]
        if not todo:
            break
        part = seeds[todo] if seeds.ndim == 2 else seeds
        fresh = evaluator.evaluate_batch(genomes[todo], evaluation, part, stop=stop)
        batch = {i: (r, results.get(i, (None, 0))[1] + 1) for i, r in zip(todo, fresh)}
        on_results(batch)
        results.update(batch)
    return [results[i][0] for i in range(len(genomes))]


class _DrawsAhead:
    """The ES's random numbers for generation g+1, drawn in a thread while generation g is evaluated.

    Drawing λ·n normals is most of ``ask``'s cost, and numpy draws without holding the GIL, so the
    coordinator's own work between two evaluations shrinks to ask's arithmetic and tell. The generator is
    keyed by generation: the same draws whether or not the run was interrupted, and whenever drawn.
    """

    def __init__(self, seed: int, plan: StagePlan, params: es.ESParams, first: int, strategy: es.Strategy) -> None:
        self._seed, self._plan, self._params, self._strategy = seed, plan, params, strategy
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix=f"es-draws-{plan.stage}")
        self._next = (first, self._pool.submit(self._draw, first))

    def _draw(self, g: int):
        return self._strategy.draw(self._params, es_generator(self._seed, self._plan, MUTATE, g))

    def take(self, g: int):
        ready, future = self._next
        d = future.result() if ready == g else self._draw(g)
        if g + 1 < self._plan.budget.generations:
            self._next = (g + 1, self._pool.submit(self._draw, g + 1))
        return d

    def __enter__(self) -> _DrawsAhead:
        return self

    def __exit__(self, *exc) -> None:
        self._pool.shutdown(wait=False, cancel_futures=True)


def run_stage(
    spec: ExperimentSpec,
    plan: StagePlan,
    frozen: dict[str, Artefact],
    evaluator: Evaluator,
    run_id: str = "",
    world: WorldConfig | None = None,
    on_generation: Callable[[GenerationRecord], None] | None = None,
    checkpoint: Checkpoint | None = None,
    max_attempts: int = MAX_ATTEMPTS,
) -> StageOutcome:
    checkpoint = checkpoint or NullCheckpoint()
    done = checkpoint.completed(plan.stage)
    if done is not None:
        return done
    world = world or WorldConfig()
    key = stage_key(spec.seed, plan, frozen, world, software())
    cached = checkpoint.cached(plan.stage, key)
    if cached is not None:
        return cached
    checkpoint.begin(plan.stage, key)
    b = plan.budget
    params = es.ESParams(b.mu, b.lam, genome_length(plan), sigma0=plan.sigma0)
    strategy = es.strategy(plan.strategy)
    evaluation = eval_spec(plan, frozen, world)
    resumed = checkpoint.resume(plan.stage, params)
    if resumed is None:
        start, state, history = 0, strategy.init(params, es_generator(spec.seed, plan, INIT)), []
    else:
        start, state, history = resumed
    outcome = None
    with _DrawsAhead(spec.seed, plan, params, start, strategy) as draws:
        for g in range(start, b.generations):
            checkpoint.check()
            t0 = time.perf_counter()
            offspring = strategy.ask(state, params, draws.take(g))
            checkpoint.offspring(plan.stage, g, offspring)
            results = _evaluate_generation(
                evaluator,
                evaluation,
                offspring.genomes,
                training_seeds(spec.seed, plan, g),
                checkpoint.known_results(plan.stage, g),
                max_attempts,
                lambda batch, g=g: checkpoint.results(plan.stage, g, batch),
                stop=checkpoint.check,
            )
            fitness = _fitness(results)
            state = strategy.tell(state, params, offspring, fitness)
            ok = fitness[np.isfinite(fitness)]
            record = GenerationRecord(
                plan.stage,
                g,
                b.generations,
                best=float(ok.max()) if ok.size else float("nan"),
                mean=float(ok.mean()) if ok.size else float("nan"),
                median=float(np.median(ok)) if ok.size else float("nan"),
                worst=float(ok.min()) if ok.size else float("nan"),
                best_so_far=state.best_fitness,
                sigma_mean=float(state.sigmas.mean()),
                evaluations=len(results),
                failed=int((~np.isfinite(fitness)).sum()),
                seconds=time.perf_counter() - t0,
            )
            history.append(record)
            outcome = None
            if g == b.generations - 1:
                # The champion is committed with the last generation, in the same transaction.
                champion, heldout = choose_champion(
                    spec, plan, state, evaluation, evaluator, frozen, run_id, stop=checkpoint.check
                )
                outcome = StageOutcome(plan.stage, champion, heldout, tuple(history))
            checkpoint.commit(plan.stage, g, state, record, outcome)
            if on_generation:
                on_generation(record)
    if outcome is None:  # the last generation commits the champion, so completed() caught this case
        raise RuntimeError(f"stage {plan.stage} has every generation but no champion")
    return outcome


def choose_champion(spec, plan, state, evaluation, evaluator, frozen, run_id, stop=None):
    """Final parents and the run's best offspring, re-evaluated on held-out layouts; best mean wins."""
    candidates = np.vstack([state.parents, state.best_genome[None]])
    sigmas = np.append(state.sigmas, state.best_sigma)
    seeds = heldout_seeds(spec.seed, plan)
    results = evaluator.evaluate_batch(candidates, evaluation, seeds, stop=stop)
    fitness = _fitness(results)
    fitness = np.where(np.isfinite(fitness), fitness, -np.inf)
    best = int(np.argmax(fitness))
    chosen = results[best]
    heldout = {
        "seeds": [int(s) for s in seeds],
        "fitness": float(chosen.fitness),
        "episode_fitness": list(chosen.episode_fitness),
        **chosen.mean_metrics(),
        # every held-out episode's own metrics, for analysis beyond the means (issue 33)
        "episodes": [
            {"seed": int(s), **e.as_dict(), "fitness": float(f)}
            for s, e, f in zip(seeds, chosen.episodes, chosen.episode_fitness)
        ],
    }
    provenance = {
        "run_id": run_id,
        "stage": plan.stage,
        "generation": state.generation,
        "seed": spec.seed,
        "experiment": spec.provenance(),
        "fitness": float(results[best].fitness),
        "fitness_function": plan.fitness,
        "steps": plan.steps,
        "heldout": heldout,
        "world": world_fields(evaluation.world),
        "software": software(),
    }
    if plan.node is not None:
        champion = node_candidate(plan.node, candidates[best], float(sigmas[best]), frozen, provenance)
    else:
        champion = candidate_artefact(plan.stage, candidates[best], float(sigmas[best]), frozen, provenance=provenance)
    return champion, heldout


def run_experiment(
    spec: ExperimentSpec,
    evaluator: Evaluator,
    run_id: str = "",
    world: WorldConfig | None = None,
    on_generation: Callable[[GenerationRecord], None] | None = None,
    on_stage: Callable[[StageOutcome], None] | None = None,
    checkpoint: Checkpoint | None = None,
) -> dict[str, StageOutcome]:
    plans = {p.stage: p for p in spec.stages()}
    world = world or spec.world
    outcomes: dict[str, StageOutcome] = {}
    lock = threading.Lock()

    def report(record: GenerationRecord) -> None:
        if on_generation:
            with lock:
                on_generation(record)

    def stage(name: str) -> StageOutcome:
        frozen = {n: outcomes[n].champion for n in plans[name].needs}
        outcome = run_stage(spec, plans[name], frozen, evaluator, run_id, world, report, checkpoint)
        with lock:
            outcomes[name] = outcome
            if on_stage:
                on_stage(outcome)
        return outcome

    # Every stage starts as soon as the champions it needs are there (SPEC §4): a composite's exploration
    # first, then decomposition and transportation side by side, then the arbitrator.
    pending = dict(plans)
    with ThreadPoolExecutor(max_workers=max(1, len(plans)), thread_name_prefix="stage") as pool:
        running: dict = {}
        while pending or running:
            ready = [name for name, plan in pending.items() if all(n in outcomes for n in plan.needs)]
            for name in ready:
                running[pool.submit(stage, name)] = name
                del pending[name]
            if not running:
                raise ConfigError("stages", f"{sorted(pending)} need champions no stage makes")
            done, _ = wait(running, return_when=FIRST_COMPLETED)
            for future in done:
                del running[future]
                future.result()  # a failed or cancelled stage ends the run
    return outcomes
