"""A paper-sized synthetic run and the api's memory and latency while many clients read it.

The run has 500 committed generations, each with the ES state of the paper's single arm (μ = 60 parents of
883 genes, their σ, the best genome): 212 MB of state that no progress view needs. ``measure`` starts a real
api server on it, then, with ``readers`` clients polling ``/generations`` and ``streams`` clients opening the
SSE stream, reports the server's resident memory before and at its peak (VmHWM) and the latency of
``GET /runs`` meanwhile.

    python -m tests.e2e.readers_load [--readers 8] [--streams 300]

prints the figures as JSON (tests/e2e/test_readers_memory.py checks the bound).
"""

from __future__ import annotations

import argparse
import json
import os
import sqlite3
import statistics
import tempfile
import threading
import time
from datetime import UTC, datetime
from pathlib import Path

import httpx
import numpy as np

from services import es
from tests.e2e.processes import BIN, Processes, api_healthy, free_port, wait_until
from worker.names import Experiment, FinalFitness, PresetName, Stage

GENERATIONS = 500
PARENTS, GENES = 60, 883


def synthetic_run(path: Path, generations: int = GENERATIONS) -> str:
    """A finished single-b run with ``generations`` full ES states, written straight into a fresh database."""
    from services.run.experiment import ExperimentSpec
    from services.run.submit import submit
    from storage.engine import ensure_schema, make_engine
    from storage.repository import SqlRepository

    url = f"sqlite:///{path}"
    engine = make_engine(url)
    ensure_schema(engine, url)
    run = submit(
        SqlRepository(engine),
        ExperimentSpec.make(Experiment.SINGLE_B, FinalFitness.F2, PresetName.SMOKE, 1),
        "paper-sized",
    )
    engine.dispose()
    now = datetime.now(UTC).replace(tzinfo=None).isoformat(sep=" ")
    rng = np.random.default_rng(0)  # the values do not matter, only the size of the stored state
    state = es.ESState(
        0,
        es.frozen_array(rng.uniform(-1, 1, (PARENTS, GENES))),
        es.frozen_array(np.full(PARENTS, 0.05)),
        es.frozen_array(rng.uniform(-1, 1, GENES)),
        0.05,
        1.0,
        0,
    )
    document = es.strategy(es.DEFAULT_STRATEGY).encode(state)
    conn = sqlite3.connect(path)
    rows = (
        (
            run.id,
            Stage.SINGLE_B,
            i,
            i,
            es.DEFAULT_STRATEGY,
            document,
            json.dumps(
                {
                    "best": float(i),
                    "mean": i / 2,
                    "median": i / 2,
                    "worst": 0.0,
                    "best_so_far": float(i),
                    "sigma_mean": 0.05,
                    "evaluations": 400,
                    "failed": 0,
                    "seconds": 1.0,
                }
            ),
            now,
        )
        for i in range(generations)
    )
    conn.executemany(
        'INSERT INTO generations (run_id, stage, "index", seq, strategy, state, metrics, committed_at) '
        "VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
        rows,
    )
    conn.execute("UPDATE runs SET status = 'SUCCEEDED', generations_done = ? WHERE id = ?", (generations, run.id))
    conn.commit()
    conn.close()
    return run.id


def _kib(pid: int, field: str) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith(field + ":"):
            return int(line.split()[1])
    raise KeyError(field)


def measure(workdir: Path, readers: int = 8, streams: int = 0, rounds: int = 5) -> dict:
    db = workdir / "paper-sized.db"
    run_id = synthetic_run(db)
    port = free_port()
    base = f"http://127.0.0.1:{port}/api/v1"
    procs = Processes(workdir)
    try:
        api = procs.start(
            "api", [str(BIN / "swarmevo"), "api", "--database-url", f"sqlite:///{db}", "--port", str(port)]
        )
        wait_until(lambda: api_healthy(base), 60, 0.3, "the api")
        httpx.get(f"{base}/runs/{run_id}/generations", params={"limit": 5}).raise_for_status()  # warm
        rss_before = _kib(api.pid, "VmRSS")
        errors: list[str] = []
        done = threading.Event()

        def reader() -> None:
            with httpx.Client(base_url=base, timeout=120) as c:
                for _ in range(rounds):
                    r = c.get(f"/runs/{run_id}/generations")
                    if r.status_code != 200 or r.json()["count"] != GENERATIONS:
                        errors.append(f"generations: {r.status_code}")

        def streamer() -> None:
            try:
                with httpx.stream("GET", f"{base}/runs/{run_id}/events", timeout=120) as r:
                    if r.status_code == 503:
                        return  # over SWARMEVO_MAX_STREAMS: refused at once, as designed
                    for line in r.iter_lines():
                        if line.startswith("event: end") or done.is_set():
                            return
            except httpx.HTTPError as exc:
                errors.append(f"stream: {exc!r}")

        latencies: list[float] = []

        def prober() -> None:
            with httpx.Client(base_url=base, timeout=120) as c:
                while not done.is_set():
                    t0 = time.perf_counter()
                    c.get("/runs")
                    latencies.append(time.perf_counter() - t0)
                    time.sleep(0.05)

        cpu_before = sum(int(x) for x in Path(f"/proc/{api.pid}/stat").read_text().split()[13:15])
        threads = [threading.Thread(target=reader) for _ in range(readers)]
        threads += [threading.Thread(target=streamer) for _ in range(streams)]
        probe = threading.Thread(target=prober)
        t0 = time.monotonic()
        probe.start()
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        wall = time.monotonic() - t0
        done.set()
        probe.join()
        cpu = (sum(int(x) for x in Path(f"/proc/{api.pid}/stat").read_text().split()[13:15]) - cpu_before) / os.sysconf(
            "SC_CLK_TCK"
        )
        return {
            "readers": readers,
            "streams": streams,
            "rounds": rounds,
            "generations": GENERATIONS,
            "state_bytes_per_generation": len(
                es.strategy(es.DEFAULT_STRATEGY).encode(
                    es.ESState(0, np.zeros((PARENTS, GENES)), np.zeros(PARENTS), np.zeros(GENES), 0.0, 0.0, 0)
                )
            ),
            "rss_before_mb": round(rss_before / 1024, 1),
            "rss_peak_mb": round(_kib(api.pid, "VmHWM") / 1024, 1),
            "rss_after_mb": round(_kib(api.pid, "VmRSS") / 1024, 1),
            "wall_s": round(wall, 2),
            "api_cpu_s": round(cpu, 2),
            "runs_latency_median_s": round(statistics.median(latencies), 4) if latencies else None,
            "runs_latency_max_s": round(max(latencies), 4) if latencies else None,
            "probes": len(latencies),
            "errors": errors[:5],
        }
    finally:
        procs.stop()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--readers", type=int, default=8)
    parser.add_argument("--streams", type=int, default=0)
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        print(json.dumps(measure(Path(tmp), args.readers, args.streams, args.rounds)))


if __name__ == "__main__":
    main()
