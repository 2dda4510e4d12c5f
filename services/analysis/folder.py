"""``swarmevo analyze``'s way of running an analysis: in a folder of its own, whose SQLite database
(``analysis.db``) holds the analysis and every recorded cell, so that running the same command again goes
on where an interrupted one stopped; the report is written beside it."""

from __future__ import annotations

import json
import os
import socket
import time
import uuid
from pathlib import Path

from services.analysis.report import write_report
from services.analysis.runner import LEASE_SECONDS, run_analysis
from services.analysis.spec import AnalysisSpec
from services.analysis.summary import summarize
from storage.door import open_repository
from storage.records import CANCELLED, FAILED, RUNNING, SUCCEEDED
from storage.repository import SqlRepository
from worker.errors import ConfigError

DATABASE = "analysis.db"


def open_folder(out: Path) -> SqlRepository:
    out.mkdir(parents=True, exist_ok=True)
    return open_repository(f"sqlite:///{out.resolve() / DATABASE}", busy_timeout_ms=3000, upgrade_old=True)


def folder_analysis(repo: SqlRepository, spec: AnalysisSpec, out: Path, name: str):
    """The folder's analysis of ``spec``: the one it holds, or a new one; another analysis there is refused."""
    held, count = repo.list_analyses(limit=2)
    if count == 0:
        return repo.create_analysis(name, spec.stored(), spec.artefact_documents(), len(spec.cells), spec.world_steps())
    record = held[0]
    if count > 1 or record.spec != spec.stored():
        raise ConfigError(
            "--out",
            f"{out} holds another analysis ({record.name}, {record.cells_done} of "
            f"{record.cells_total} cells); give the same champions and grid to go on with it, or "
            "another folder",
        )
    if record.status in (FAILED, CANCELLED):  # the same command again goes on, its recorded cells kept
        return repo.requeue_analysis(record.id)
    return record


def analyze_in_folder(
    spec: AnalysisSpec, out: Path, make_evaluator, command: str = "swarmevo analyze", log=print
) -> dict:
    """Run (or go on with) ``spec`` in ``out`` and write its report; returns the summary. ``make_evaluator()``
    gives the Evaluator (services/run/evaluators.py, a layer above this package), called only when there
    are cells to evaluate."""
    repo = open_folder(out)
    record = folder_analysis(repo, spec, out, out.resolve().name)
    if record.status != SUCCEEDED:
        owner = f"analyze:{socket.gethostname()}:{os.getpid()}:{uuid.uuid4().hex[:8]}"
        claimed = _claim(repo, record.id, owner, log)
        before = claimed.world_steps_done
        if claimed.cells_done:
            log(f"going on: {claimed.cells_done} of {claimed.cells_total} cells recorded")
        evaluator = make_evaluator()
        t0 = time.monotonic()
        record = run_analysis(
            repo, record.id, owner, evaluator, progress=lambda done, total: log(f"cell {done}/{total}")
        )
        wall = time.monotonic() - t0
        if record.status != SUCCEEDED:
            raise ConfigError(
                "analysis",
                f"ended {record.status}: {record.reason}; its {record.cells_done} recorded "
                f"cells stay in {out / DATABASE}, and the same command goes on with the rest",
            )
        meta = {
            "command": command,
            "workers": getattr(evaluator, "workers", 1),
            "wall_seconds": wall,
            "world_steps_this_invocation": record.world_steps_done - before,
        }
    else:
        meta = _previous_run(out) or {"command": command}  # the folder's report, rewritten as it was
    # the table is made again from the recorded cells, so a newer swarmevo's report covers an older run
    summary = summarize(spec, repo.analysis_cells(record.id))
    write_report(summary, out, meta)
    return summary


def _claim(repo, analysis_id, owner, log):
    deadline = time.monotonic() + LEASE_SECONDS + 5
    said = False
    while True:
        claimed = repo.claim_analysis(owner, LEASE_SECONDS, analysis_id)
        if claimed is not None:
            return claimed
        current = repo.get_analysis(analysis_id)
        if current.status != RUNNING or time.monotonic() > deadline:
            raise ConfigError(
                "--out",
                f"the analysis is {current.status}, held by {current.lease_owner} until "
                f"{current.lease_expires_at} UTC: is another swarmevo analyze running on this folder?",
            )
        if not said:
            log(f"waiting for the lease of an earlier process ({current.lease_owner}) to expire")
            said = True
        time.sleep(1.0)


def _previous_run(out: Path) -> dict | None:
    try:
        return json.loads((out / "analysis.json").read_text()).get("run")
    except (OSError, ValueError, AttributeError):
        return None
