"""The api's rate in two trees side by side (docs/speed.md: The api and the database): four servers at once, the tree
at OLD_TREE (a git worktree, e.g. of commit c215120, before issue 31's speed work) and this one, each on
SQLite and on PostgreSQL (a server of tests/postgres.py), both filled with the committed comparison; each
route driven by wrk (Debian's `wrk`), 16 connections, SECONDS a round, ROUNDS rounds interleaved; prints each
server's median and per-round rates (negative: some answers were not 2xx).

    git worktree add /tmp/old c215120
    sed -i 's/http=bounded_protocol(settings))/http=bounded_protocol(settings), loop="asyncio")/' /tmp/old/api/server.py
    python -m tests.e2e.api_before_after /tmp/old 3 3

(The sed gives the old tree the event loop it had: with uvloop installed, uvicorn's "auto" would pick it.)"""

import os
import re
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from services.benchmarks.databases import seed_with_comparison
from tests.postgres import postgres_server

old, rounds, seconds = sys.argv[1], int(sys.argv[2]), sys.argv[3]
ROOT = Path(__file__).resolve().parents[2]
PY = sys.executable
routes = ["/api/v1/health", "/api/v1/names", "/api/v1/runs", "/api/v1/champions"]
tmp = tempfile.mkdtemp()
with postgres_server() as db:
    urls = {"sqlite": f"sqlite:///{tmp}/a.db", "postgresql": db()}
    for u in urls.values():
        seed_with_comparison(u)
    procs, ports = [], {}
    for tree in ("old", "new"):
        for backend, url in urls.items():
            port = 8800 + len(ports)
            env = dict(os.environ, PYTHONPATH=old if tree == "old" else str(ROOT))
            procs.append(
                subprocess.Popen(
                    [PY, "-m", "api.cli", "api", "--database-url", url, "--port", str(port)],
                    env=env,
                    cwd=old if tree == "old" else ROOT,
                    stdout=subprocess.DEVNULL,
                    stderr=subprocess.DEVNULL,
                    start_new_session=True,
                )
            )
            ports[(tree, backend)] = port
    time.sleep(10)
    rates = {k: {r: [] for r in routes} for k in ports}
    try:
        for _ in range(rounds):
            for r in routes:
                for k, port in ports.items():
                    out = subprocess.run(
                        ["wrk", "-t1", "-c16", f"-d{seconds}s", f"http://127.0.0.1:{port}{r}"],
                        capture_output=True,
                        text=True,
                    ).stdout
                    rate = float(re.search(r"Requests/sec:\s+([\d.]+)", out).group(1))
                    bad = re.search(r"Non-2xx or 3xx responses: (\d+)", out)
                    rates[k][r].append(rate if not bad else -rate)
    finally:
        for p in procs:
            os.killpg(p.pid, signal.SIGTERM)
    for k in ports:
        print(k, {r: (round(statistics.median(v)), [round(x) for x in v]) for r, v in rates[k].items()})
shutil.rmtree(tmp, ignore_errors=True)
