"""``swarmevo bench storage``: what the coordinator's writes of one generation and the api's read queries cost,
on each database given, measured side by side (the databases take turns, generation by generation).

A generation is written as the coordinator writes it (services/run/sql_store.py): its λ offspring
(``save_candidates``), their results with two episodes each (``record_results``), then the commit of the ES
state, the metrics and the run's progress (``commit_generation``). The state is the paper's single arm's:
μ = 60 parents of 883 genes with their σ and the best genome, encoded by the (μ,λ)-ES itself. The reads are
the queries behind GET /runs, /runs/{id}, /runs/{id}/generations and /champions, through the repository.
"""

from __future__ import annotations

import statistics
import time

import numpy as np

from services import es
from services.run.checkpoint import state_to_row
from services.run.experiment import ExperimentSpec
from services.run.submit import submit
from storage.codecs import genome_bytes
from storage.door import open_repository
from storage.records import CANCELLED
from storage.repository import CandidateResultRow
from worker.names import Experiment, FinalFitness, PresetName, Stage
from worker.seeding import generator

MU, GENES, LAM = 60, 883, 400
OWNER = "bench-storage"
EPISODE = {
    "fitness": 1.5,
    "collected": 3,
    "unpacked": 0,
    "collisions": 12,
    "f1": 3.0,
    "f2": 1.5,
    Stage.EXPLORATION: 0.4,
    Stage.DECOMPOSITION: 0.0,
    Stage.TRANSPORTATION: 0.2,
    "steps": 1500,
}
"""An episode's record of about the size a real one has (its values do not matter)."""


def _state(rng: np.random.Generator, generation: int) -> dict:
    state = es.ESState(
        generation,
        es.frozen_array(rng.uniform(-1, 1, (MU, GENES))),
        es.frozen_array(np.full(MU, 0.05)),
        es.frozen_array(rng.uniform(-1, 1, GENES)),
        0.05,
        1.0,
        0,
    )
    return state_to_row(es.DEFAULT_STRATEGY, state)


class _Run:
    """One run on one database, claimed by the benchmark, written a generation at a time."""

    def __init__(self, url: str) -> None:
        self.repo = open_repository(url)
        spec = ExperimentSpec.make(Experiment.SINGLE_B, FinalFitness.F2, PresetName.SMOKE, 1)
        self.run = submit(self.repo, spec, "bench storage")
        self.repo.claim_run(OWNER, 3600)
        self.rng = generator(0)  # the values do not matter, only their sizes
        self.next = 0

    def generation(self, lam: int) -> dict[str, float]:
        g, rng, repo, run_id = self.next, self.rng, self.repo, self.run.id
        rows = [(i, genome_bytes(rng.uniform(-1, 1, GENES)), 0.05) for i in range(lam)]
        results = [CandidateResultRow(i, float(rng.normal()), [EPISODE, EPISODE], 1, None) for i in range(lam)]
        state = _state(rng, g + 1)
        metrics = {
            "best": 2.0,
            "mean": 1.0,
            "median": 1.0,
            "worst": 0.0,
            "best_so_far": 2.0,
            "sigma_mean": 0.05,
            "evaluations": lam,
            "failed": 0,
            "seconds": 1.0,
        }
        progress = {
            "generations_done": g + 1,
            "evaluations_done": (g + 1) * lam,
            "world_steps_done": 0,
            "best_fitness": 2.0,
            "mean_fitness": 1.0,
            "evals_per_second": 100.0,
        }
        out = {}
        t0 = time.perf_counter()
        repo.save_candidates(run_id, OWNER, Stage.SINGLE_B, g, rows)
        t1 = time.perf_counter()
        repo.record_results(run_id, OWNER, Stage.SINGLE_B, g, results)
        t2 = time.perf_counter()
        repo.commit_generation(run_id, OWNER, Stage.SINGLE_B, g, state, metrics, progress)
        t3 = time.perf_counter()
        out.update(save_candidates=t1 - t0, record_results=t2 - t1, commit_generation=t3 - t2, generation=t3 - t0)
        self.next += 1
        return out

    def reads(self) -> dict[str, float]:
        repo, run_id, out = self.repo, self.run.id, {}
        for name, read in (
            ("list_runs", lambda: repo.list_runs()),
            ("get_run", lambda: repo.get_run(run_id)),
            ("generation_metrics", lambda: repo.generation_metrics(run_id)),
            ("champions", lambda: repo.champions()),
        ):
            t0 = time.perf_counter()
            read()
            out[name] = time.perf_counter() - t0
        return out

    def close(self) -> None:
        self.repo.finish_run(self.run.id, OWNER, CANCELLED, "bench storage")
        self.repo.engine.dispose()


def bench_storage(urls: list[tuple[str, str]], generations: int = 10, lam: int = LAM, reads: int = 20) -> dict:
    """For each ``(label, url)``: the median milliseconds of each write of a generation (``generations`` of
    them, the databases taking turns) and of each read query (``reads`` rounds, over the generations
    written), with their ratio to the first database's."""
    runs = [(label, _Run(url)) for label, url in urls]
    times: dict[str, dict[str, list[float]]] = {label: {} for label, _ in runs}
    try:
        for _ in range(generations):
            for label, run in runs:
                for k, v in run.generation(lam).items():
                    times[label].setdefault(k, []).append(v)
        for _ in range(reads):
            for label, run in runs:
                for k, v in run.reads().items():
                    times[label].setdefault(k, []).append(v)
    finally:
        for _, run in runs:
            run.close()
    medians = {label: {k: 1000 * statistics.median(v) for k, v in parts.items()} for label, parts in times.items()}
    first = runs[0][0]
    return {
        "mu": MU,
        "genes": GENES,
        "lam": lam,
        "generations": generations,
        "reads": reads,
        "state_bytes": len(_state(generator(0), 1)["document"]),
        "databases": [
            {
                "backend": label,
                "ms": {k: round(v, 3) for k, v in medians[label].items()},
                "ratio": {k: round(v / medians[first][k], 3) for k, v in medians[label].items()},
            }
            for label, _ in runs
        ],
    }
