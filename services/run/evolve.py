"""``swarmevo evolve``: one experiment on this machine (in process or on a local/joined Ray), with a
progress bar, leaving the history, the champions and the plots in an output folder."""

from __future__ import annotations

import csv
import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TextIO

from rich.console import Console
from rich.progress import BarColumn, TextColumn, TimeRemainingColumn
from rich.progress import Progress as RichProgress

from services.run.evaluators import evaluator_for
from services.run.experiment import ExperimentSpec
from services.run.folder_run import RUN_DB, FolderRun
from services.run.pipeline import GenerationRecord, StageOutcome
from services.run.plots import fitness_plots
from worker.controllers.artefact import save as save_artefact
from worker.sim.config import WorldConfig


def measure_step_seconds(steps: int = 300, world: WorldConfig | None = None) -> float:
    """Seconds per world step on this machine: a short run of the benchmark world with ``world``'s robots
    (in an arena scaled to their number when ``world``'s arena is not the paper's)."""
    from worker.bench import bench_sim

    world = world or WorldConfig()
    paper = WorldConfig()
    arena = "same" if (world.arena_width, world.arena_height) == (paper.arena_width, paper.arena_height) else "scaled"
    return bench_sim(repetitions=1, steps=steps, robots=world.n_robots, arena=arena)["us_per_step_median"] * 1e-6


class Progress:
    """Progress of one evolve call: on a terminal, a rich progress bar over the run's world steps with the
    stage, generation, fitness, evaluation rate and ETA; elsewhere (a log, a pipe) one such line per generation."""

    def __init__(self, spec: ExperimentSpec, stream: TextIO | None = None, earlier: Sequence[dict] = ()) -> None:
        """``stream``: default the standard error of the moment; ``earlier``: the generations a resumed run
        had committed before."""
        stream = stream or sys.stderr
        self.stream = stream
        self.total = spec.world_steps()
        self.plans = {p.stage: p for p in spec.stages()}
        self.done = sum(self.plans[row["stage"]].generation_steps() for row in earlier)
        self.done_before = self.done
        self.t0 = time.perf_counter()
        self.tty = stream.isatty()
        self._bar = None
        if self.tty:
            self._bar = RichProgress(
                BarColumn(bar_width=24),
                TextColumn("{task.fields[line]}"),
                TextColumn("ETA"),
                TimeRemainingColumn(),
                console=Console(file=stream),
            )
            self._task = self._bar.add_task("evolve", total=self.total, completed=self.done, line="starting")
            self._bar.start()

    def update(self, r: GenerationRecord) -> None:
        self.done += self.plans[r.stage].generation_steps()
        line = (
            f"{r.stage:<14} gen {r.generation + 1}/{r.generations}  best {r.best:10.3f}  mean {r.mean:10.3f}  "
            f"{r.evals_per_second:6.1f} eval/s"
        )
        if self._bar is not None:
            self._bar.update(self._task, completed=self.done, line=line)
            return
        elapsed = time.perf_counter() - self.t0
        now = self.done - self.done_before  # this call's pace, not the resumed run's
        eta = elapsed * (self.total - self.done) / now if now else float("nan")
        self.stream.write(f"{line}  ETA {eta:6.0f} s\n")
        self.stream.flush()

    def stage_done(self, stage: str) -> None:
        self.done += self.plans[stage].heldout_steps()
        if self._bar is not None:
            self._bar.update(self._task, completed=self.done)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.stop()


RUN_FILES = (
    RUN_DB,
    f"{RUN_DB}-wal",
    f"{RUN_DB}-shm",
    "summary.json",
    "history.jsonl",
    "history.csv",
    "experiment.json",
    "champions",
    "fitness.png",
    "subtasks.png",
)
"""What ``evolve`` leaves in its folder: a folder holding any of them holds a run."""


def evolve(
    spec: ExperimentSpec | None,
    out: Path,
    workers: int,
    stream: TextIO | None = None,
    resume: bool = False,
) -> dict:
    """Runs ``spec`` in ``out`` (its database, history, champions and plots); with ``resume``, goes on with
    the run ``out`` holds (``spec``, if given, must be that run's)."""
    folder = FolderRun.resume(out, spec) if resume else FolderRun.start(spec, out)
    try:
        return _evolve(folder, workers, stream or sys.stderr)  # read now: a default would keep the import's
    finally:
        folder.close()


def _evolve(folder: FolderRun, workers: int, stream: TextIO) -> dict:
    spec, out = folder.spec, folder.out
    (out / "champions").mkdir(exist_ok=True)
    source = getattr(spec, "source", None)
    if source is not None:  # a document's run keeps the document it ran, verbatim
        (out / "experiment.json").write_text(json.dumps(source, indent=2, ensure_ascii=False) + "\n")
    earlier = folder.history()
    step_seconds = measure_step_seconds(world=spec.world)
    plans = {p.stage: p for p in spec.stages()}
    steps = spec.world_steps()
    what = (
        f"{spec.document.name} ({spec.experiment} {spec.fitness})"
        if source is not None
        else f"{spec.experiment} {spec.fitness}"
    )
    left = steps - sum(plans[row["stage"]].generation_steps() for row in earlier)
    stream.write(
        (f"resuming after {len(earlier)} committed generations: " if earlier else "")
        + f"{what} preset {spec.preset} seed {spec.seed}: {left:,} world steps, "
        f"about {left * step_seconds / workers:,.0f} s on {workers} worker(s) "
        f"at {step_seconds * 1e6:.0f} µs/step measured here\n"
    )
    evaluator = evaluator_for(workers)
    progress = Progress(spec, stream, earlier)
    t0 = time.perf_counter()
    with (out / "history.jsonl").open("w") as jsonl:
        for row in earlier:
            jsonl.write(json.dumps(row) + "\n")
        jsonl.flush()

        def on_generation(r: GenerationRecord) -> None:
            jsonl.write(json.dumps(r.as_dict()) + "\n")
            jsonl.flush()
            progress.update(r)

        def on_stage(o: StageOutcome) -> None:
            progress.stage_done(o.stage)
            save_artefact(o.champion, out / "champions" / f"{o.stage}.json")

        try:
            outcomes = folder.execute(evaluator, on_generation, on_stage)
        finally:
            progress.close()
    wall = time.perf_counter() - t0
    for name, o in outcomes.items():  # as stored: also a stage that ended before this call
        save_artefact(o.champion, out / "champions" / f"{name}.json")
    # The history as committed, whole: what the live file had, in one order, whatever was interrupted
    history = folder.history()
    with (out / "history.jsonl").open("w") as jsonl:
        jsonl.writelines(json.dumps(row) + "\n" for row in history)
    with (out / "history.csv").open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(history[0]))
        writer.writeheader()
        writer.writerows(history)
    plots = fitness_plots(history, out)
    summary = {
        "spec": spec.as_dict(),
        "run_id": folder.run.id,
        "database": RUN_DB,
        "world_steps": steps,
        "wall_seconds": round(wall, 2),
        "resumed_after_generations": len(earlier),
        "workers": workers,
        "champions": {name: {"file": f"champions/{name}.json", "heldout": o.heldout} for name, o in outcomes.items()},
        "plots": [p.name for p in plots],
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    return summary
