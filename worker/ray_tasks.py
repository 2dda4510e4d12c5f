"""The Ray task that wraps ``evaluate`` for the coordinator's RayEvaluator."""

from __future__ import annotations

import os
import socket
import time

import ray

from worker.evaluate import EvalSpec, evaluate
from worker.heap import settle


@ray.remote(num_cpus=1)
def evaluate_chunk(spec: EvalSpec, genomes, seeds, start: int):
    """Evaluate one chunk; returns (start, results, compute seconds, where it ran, wall-clock end)."""
    t0 = time.perf_counter()
    results = evaluate(genomes, spec, seeds)
    settle()  # the first chunk of this worker process compiled its kernels: freeze them out of the collector
    where = f"{ray.util.get_node_ip_address()}:{socket.gethostname()}:{os.getpid()}"
    return start, results, time.perf_counter() - t0, where, time.time()
