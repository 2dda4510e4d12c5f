"""A load generator for ``swarmevo bench api``: ``connections`` keep-alive HTTP/1.1 clients, each sending its
next request as soon as the last answer is in, for ``seconds``, over a list of paths in turn.

It speaks raw HTTP on asyncio streams rather than through an HTTP library, so that one client core can
drive a server faster than the server answers (httpx spends more per request than the api does). It reads
the status line, the headers and a ``content-length`` body; that is all the api's JSON routes send.
"""

from __future__ import annotations

import asyncio
import statistics
import time
from dataclasses import dataclass
from urllib.parse import urlsplit


@dataclass(frozen=True)
class PathLoad:
    path: str
    requests: int
    errors: int
    """Answers other than 2xx, and requests whose connection failed."""
    per_second: float
    p50_ms: float
    p99_ms: float

    def as_dict(self) -> dict:
        return {
            "path": self.path,
            "requests": self.requests,
            "errors": self.errors,
            "per_second": round(self.per_second, 1),
            "p50_ms": round(self.p50_ms, 2),
            "p99_ms": round(self.p99_ms, 2),
        }


def _quantile(values: list[float], q: float) -> float:
    if not values:
        return float("nan")
    if len(values) == 1:
        return values[0]
    return statistics.quantiles(values, n=100, method="inclusive")[round(q * 100) - 1]


async def _read_answer(reader: asyncio.StreamReader) -> int:
    head = await reader.readuntil(b"\r\n\r\n")
    lines = head.split(b"\r\n")
    status = int(lines[0].split(b" ", 2)[1])
    length = 0
    for line in lines[1:]:
        name, _, value = line.partition(b":")
        if name.strip().lower() == b"content-length":
            length = int(value)
    if length:
        await reader.readexactly(length)
    return status


async def _client(
    host: str,
    port: int,
    requests: list[bytes],
    offset: int,
    until: float,
    latencies: list[list[float]],
    errors: list[int],
) -> None:
    reader, writer = await asyncio.open_connection(host, port)
    i = offset
    try:
        while time.perf_counter() < until:
            k = i % len(requests)
            i += 1
            start = time.perf_counter()
            writer.write(requests[k])
            try:
                status = await _read_answer(reader)
            except (asyncio.IncompleteReadError, ConnectionError):
                errors[k] += 1
                writer.close()
                reader, writer = await asyncio.open_connection(host, port)
                continue
            latencies[k].append(time.perf_counter() - start)
            if not 200 <= status < 300:
                errors[k] += 1
    finally:
        writer.close()


def drive(
    url: str, paths: list[str], connections: int = 16, seconds: float = 10.0, headers: dict[str, str] | None = None
) -> list[PathLoad]:
    """Load ``paths`` of the server at ``url`` for ``seconds``: for each path, then for all of them ("all"),
    the answers, the errors, the rate and the latency quantiles (from sending a request to its answer's last
    byte)."""
    parts = urlsplit(url)
    host, port = parts.hostname or "127.0.0.1", parts.port or 80
    extra = "".join(f"{k}: {v}\r\n" for k, v in (headers or {}).items())
    requests = [f"GET {p} HTTP/1.1\r\nhost: {host}:{port}\r\n{extra}\r\n".encode() for p in paths]
    latencies: list[list[float]] = [[] for _ in paths]
    errors = [0 for _ in paths]

    async def main() -> float:
        start = time.perf_counter()
        until = start + seconds
        await asyncio.gather(*(_client(host, port, requests, c, until, latencies, errors) for c in range(connections)))
        return time.perf_counter() - start

    elapsed = asyncio.run(main())
    every = sorted(x for lat in latencies for x in lat)
    return [_load(path, lat, err, elapsed) for path, lat, err in zip(paths, latencies, errors)] + [
        _load("all", every, sum(errors), elapsed)
    ]


def _load(path: str, latencies: list[float], errors: int, elapsed: float) -> PathLoad:
    ordered = sorted(latencies)
    return PathLoad(
        path,
        len(ordered),
        errors,
        len(ordered) / elapsed,
        1000 * _quantile(ordered, 0.50),
        1000 * _quantile(ordered, 0.99),
    )
