"""``swarmevo bench api``: a real ``swarmevo api`` on each database given, on loopback, driven by concurrent
keep-alive clients (http_load.py); the rate and the p50/p99 latency of each route.

The servers run side by side and take turns, route by route and round by round, so that their figures are
measured under the same load of the machine; the report gives the median of the rounds. An empty database
is first filled with the committed comparison of the small preset (9 runs, 18 champions); one that holds
data is only read. No run is going meanwhile.
"""

from __future__ import annotations

import os
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

from services.benchmarks.databases import is_empty, seed_with_comparison
from services.benchmarks.http_load import drive
from storage.door import shown_url

ROUTES = ("/api/v1/health", "/api/v1/names", "/api/v1/runs", "/api/v1/champions")


def _swarmevo() -> list[str]:
    script = Path(sys.executable).with_name("swarmevo")
    return [str(script)] if script.exists() else [sys.executable, "-m", "api.cli"]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _healthy(base: str) -> bool:
    try:
        with urllib.request.urlopen(f"{base}/api/v1/health", timeout=2) as r:
            return r.status == 200
    except OSError:
        return False


class _Server:
    def __init__(self, url: str, log: Path) -> None:
        self.port = _free_port()
        self.base = f"http://127.0.0.1:{self.port}"
        self._log = log.open("w")
        env = dict(os.environ, SWARMEVO_DATABASE_URL=url)  # not in argv, where a password is anyone's to read
        self.proc = subprocess.Popen(
            [*_swarmevo(), "api", "--port", str(self.port)],
            env=env,
            stdout=self._log,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
        deadline = time.monotonic() + 90
        while not _healthy(self.base):
            if self.proc.poll() is not None or time.monotonic() > deadline:
                self.stop()
                raise RuntimeError(f"the api on {shown_url(url)} did not start: {log.read_text()[-1500:]}")
            time.sleep(0.25)

    def stop(self) -> None:
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGTERM)
            try:
                self.proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()
        self._log.close()


def bench_api(
    urls: list[tuple[str, str]],
    routes: tuple[str, ...] = ROUTES,
    connections: int = 16,
    seconds: float = 5.0,
    rounds: int = 3,
) -> dict:
    """For each ``(label, url)`` and each route: requests a second, p50 and p99 in ms (medians over
    ``rounds``), the errors (any answer but 2xx), and the rate's ratio to the first database's."""
    for _, url in urls:
        if is_empty(url):
            seed_with_comparison(url)
    with tempfile.TemporaryDirectory(prefix="swarmevo-bench-api-") as tmp:
        servers = []
        try:
            for i, (label, url) in enumerate(urls):
                servers.append((label, _Server(url, Path(tmp) / f"api-{i}.log")))
            loads: dict[str, dict[str, list]] = {label: {r: [] for r in routes} for label, _ in servers}
            for _ in range(rounds):
                for route in routes:
                    for label, server in servers:
                        loads[label][route].append(drive(server.base, [route], connections, seconds)[0])
        finally:
            for _, server in servers:
                server.stop()
    first = servers[0][0]

    def summary(label: str, route: str) -> dict:
        runs = loads[label][route]
        rate = statistics.median(x.per_second for x in runs)
        return {
            "route": route,
            "per_second": round(rate, 1),
            "p50_ms": round(statistics.median(x.p50_ms for x in runs), 2),
            "p99_ms": round(statistics.median(x.p99_ms for x in runs), 2),
            "errors": sum(x.errors for x in runs),
            "requests": sum(x.requests for x in runs),
            "ratio": round(rate / statistics.median(x.per_second for x in loads[first][route]), 3),
        }

    return {
        "connections": connections,
        "seconds": seconds,
        "rounds": rounds,
        "cpus": os.cpu_count(),
        "databases": [{"backend": label, "routes": [summary(label, r) for r in routes]} for label, _ in servers],
    }
