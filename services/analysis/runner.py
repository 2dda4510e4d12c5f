"""Runs a stored analysis: each cell not yet recorded is one batch through the Evaluator (the champion on
every layout, as evolution evaluates a candidate), recorded as it comes back; then the summary.

Every cell is a pure function of the champion, its world and the layouts, so the numbers are the same on
any number of workers, in any order, and after any number of restarts: a restart evaluates only the cells
that were not recorded. The process holds the analysis's lease while it works (a heartbeat renews it) and
stops when the lease is lost, a cancel is asked or the process is stopping.
"""

from __future__ import annotations

import logging
import threading
import time
from concurrent.futures import FIRST_EXCEPTION, ThreadPoolExecutor, wait

import numpy as np

from services.analysis.spec import AnalysisSpec, Cell
from services.analysis.summary import summarize
from storage.records import CANCELLED, FAILED, SUCCEEDED, AnalysisRecord, LeaseLost, StorageUnavailable
from worker.evaluate import EvalSpec

log = logging.getLogger("swarmevo.analysis")

LEASE_SECONDS = 30.0
PATIENCE_SECONDS = 120.0
"""How long a busy or briefly unavailable database is waited for before the analysis gives up."""


class AnalysisCancelled(Exception):
    pass


class AnalysisFailed(Exception):
    pass


class AnalysisHalted(Exception):
    """The process is stopping: the analysis stays RUNNING, for whoever takes its lease next."""


def stored_spec(repo, record: AnalysisRecord) -> AnalysisSpec:
    return AnalysisSpec.from_stored(record.spec, repo.artefact)


def eval_spec(spec: AnalysisSpec, cell: Cell) -> EvalSpec:
    champion = spec.champions[cell.champion]
    return EvalSpec(champion.artefact.task, champion.fitness, spec.steps, cell.world, champion=champion.artefact)


def patiently(call, halt: threading.Event | None = None):
    """``call()``, again after a busy or unavailable database, for up to PATIENCE_SECONDS."""
    deadline, delay = time.monotonic() + PATIENCE_SECONDS, 0.5
    while True:
        try:
            return call()
        except StorageUnavailable:
            if time.monotonic() + delay > deadline or (halt is not None and halt.is_set()):
                raise
            log.warning("the database is unavailable; trying again in %.1f s", delay)
            time.sleep(delay)
            delay = min(2 * delay, 10.0)


def cells_in_flight(workers: int, layouts: int) -> int:
    """Batches at once: enough cells that their episodes cover every worker, and one more so that the
    workers do not idle while a finished cell is recorded (at most 8: a cell is already many tasks)."""
    return max(1, min(8, -(-workers // max(1, layouts)) + (1 if workers > 1 else 0)))


def run_analysis(
    repo,
    analysis_id: str,
    owner: str,
    evaluator,
    lease_seconds: float = LEASE_SECONDS,
    progress=None,
    batches: int | None = None,
    halt: threading.Event | None = None,
) -> AnalysisRecord:
    """Evaluate the analysis's missing cells under ``owner``'s lease (claimed by the caller) and finish it.
    ``progress(cells_done, cells_total)`` is called after each recorded cell; ``batches``: cells in flight
    at once (default ``cells_in_flight``); ``halt`` set: stop, leaving it RUNNING."""
    lost = threading.Event()
    heartbeat = threading.Thread(
        target=_heartbeat,
        args=(repo, analysis_id, owner, lease_seconds, lost, halt),
        daemon=True,
        name=f"analysis-lease-{analysis_id[:8]}",
    )
    heartbeat.start()

    def stop() -> None:
        if halt is not None and halt.is_set():
            raise AnalysisHalted("the process is stopping")
        if lost.is_set():
            raise LeaseLost(f"analysis {analysis_id} is no longer leased to {owner}")
        if patiently(lambda: repo.get_analysis(analysis_id), halt).cancel_requested:
            raise AnalysisCancelled("cancelled on request")

    try:
        spec = stored_spec(repo, patiently(lambda: repo.get_analysis(analysis_id), halt))
        seeds = np.array(spec.layout_seeds(), dtype=np.uint64)
        done = {(c.champion, c.condition) for c in patiently(lambda: repo.analysis_cells(analysis_id), halt)}
        todo = [c for c in spec.cells if (c.champion, c.condition.key) not in done]

        def one(cell: Cell) -> None:
            stop()
            t0 = time.perf_counter()
            result = evaluator.evaluate_batch(np.zeros((1, 0)), eval_spec(spec, cell), seeds, stop)[0]
            if result.error is not None or len(result.episodes) != len(seeds):
                raise AnalysisFailed(
                    f"{spec.champions[cell.champion].label} under {cell.condition.key}: "
                    f"{result.error or 'episodes missing'}"
                )
            episodes = [{**e.as_dict(), "fitness": f} for e, f in zip(result.episodes, result.episode_fitness)]
            now = patiently(
                lambda: repo.record_analysis_cell(
                    analysis_id,
                    owner,
                    cell.champion,
                    cell.condition.key,
                    episodes,
                    time.perf_counter() - t0,
                    spec.cell_steps(cell),
                ),
                halt,
            )
            if progress is not None:
                current = patiently(lambda: repo.get_analysis(analysis_id), halt)
                progress(current.cells_done, current.cells_total)
            log.info(
                "analysis %s: cell %d of %d (%s)", analysis_id[:8], now.seq + 1, len(spec.cells), cell.condition.key
            )

        _evaluate(todo, one, batches or cells_in_flight(int(getattr(evaluator, "workers", 1)), spec.layouts), lost)
        stop()  # a cancel asked while the last cells came back still cancels
        cells = patiently(lambda: repo.analysis_cells(analysis_id), halt)
        patiently(lambda: repo.finish_analysis(analysis_id, owner, SUCCEEDED, summary=summarize(spec, cells)), halt)
    except AnalysisCancelled as exc:
        _finish_quietly(repo, analysis_id, owner, CANCELLED, str(exc))
    except LeaseLost:
        log.warning("analysis %s: lease lost; another process has it", analysis_id[:8])
    except AnalysisHalted:
        log.info("analysis %s stays RUNNING for the next process", analysis_id[:8])
    except BaseException as exc:
        if not isinstance(exc, Exception):  # Ctrl-C, or the interpreter stopping: left for the next process
            raise
        _finish_quietly(repo, analysis_id, owner, FAILED, f"{type(exc).__name__}: {exc}")
        raise
    finally:
        lost.set()
        heartbeat.join(timeout=5)
    return repo.get_analysis(analysis_id)


def _evaluate(todo: list[Cell], one, in_flight: int, lost: threading.Event) -> None:
    """``one(cell)`` for every cell, ``in_flight`` at a time; the first failure (or Ctrl-C) stops the rest
    (``lost`` set makes their ``stop()`` raise) and is raised."""
    pool = ThreadPoolExecutor(max_workers=in_flight, thread_name_prefix="analysis-cell")
    try:
        futures = [pool.submit(one, cell) for cell in todo]
        finished, _ = wait(futures, return_when=FIRST_EXCEPTION)
        failure = next((f.exception() for f in finished if f.exception() is not None), None)
        if failure is not None:
            raise failure
    except BaseException:
        lost.set()
        pool.shutdown(wait=True, cancel_futures=True)
        raise
    pool.shutdown(wait=True)


def _finish_quietly(repo, analysis_id, owner, status, reason) -> None:
    try:
        patiently(lambda: repo.finish_analysis(analysis_id, owner, status, reason))
    except LeaseLost:
        pass


def _heartbeat(repo, analysis_id, owner, lease_seconds, lost: threading.Event, halt) -> None:
    while not lost.wait(lease_seconds / 3):
        if halt is not None and halt.is_set():
            return
        try:
            if not repo.renew_analysis_lease(analysis_id, owner, lease_seconds):
                lost.set()
        except Exception:  # a database briefly unavailable: the next beat tries again before the lease ends
            log.warning("analysis %s: lease renewal failed", analysis_id[:8], exc_info=True)
