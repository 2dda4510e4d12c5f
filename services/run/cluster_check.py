"""``swarmevo cluster check``: every Ray node with CPUs takes a task, and each answers with what a run
depends on, compared with the machine that asks: the same versions of swarmevo and of the libraries
beneath it, the same code, and the same bits of two fixed episodes (a scripted one, whose numpy math must
take one path on every x86-64 CPU, and a composite controller's, compiled by numba on that node). A node
that differs would evolve other results than its neighbours, so it is named with what differs."""

from __future__ import annotations

import hashlib
import json
import os
import platform
import socket
import time
from dataclasses import dataclass
from importlib.metadata import PackageNotFoundError, version

PROBE_SEED = 20_181_215
PROBE_STEPS = 300
LIBRARIES = ("swarmevo", "numpy", "numba", "llvmlite", "pymunk", "ray")
SAME = ("python", "machine", *LIBRARIES, "code", "episodes")
"""What every node must share with the one that asks."""


def _version(name: str) -> str:
    try:
        return version(name)
    except PackageNotFoundError:
        return "missing"


def _probe_controller(n_robots: int):
    from worker.controllers.artefact import composite_artefact, elman_artefact
    from worker.controllers.elman import ElmanShape
    from worker.controllers.swarm import TreeController
    from worker.controllers.tasks import TASKS, allocation_inputs
    from worker.names import Stage
    from worker.seeding import generator

    def net(task: str, k: int):
        spec = TASKS[task]
        n = ElmanShape(len(spec.inputs), spec.hidden, spec.outputs).n_genes
        return elman_artefact(task, generator(PROBE_SEED, k).uniform(-1.0, 1.0, n), 0.05)

    leaves = [net(Stage.EXPLORATION, 1), net(Stage.DECOMPOSITION, 2), net(Stage.TRANSPORTATION, 3)]
    n = ElmanShape(len(allocation_inputs(3)), 10, 3).n_genes
    return TreeController(composite_artefact(generator(PROBE_SEED, 4).uniform(-1.0, 1.0, n), 0.05, leaves), n_robots)


def probe(bench_steps: int = 300) -> dict:
    """What this process would evolve with: where it is, its versions, its code and two episodes' bits."""
    from services.run.stage_cache import code_digest
    from worker.bench import bench_sim
    from worker.episode import run_episode, run_scripted
    from worker.sim.world import World

    t0 = time.perf_counter()
    world = World()
    episodes = [
        run_scripted(world, PROBE_SEED, PROBE_STEPS).as_dict(),
        run_episode(world, _probe_controller(world.config.n_robots), PROBE_SEED, PROBE_STEPS).as_dict(),
    ]
    try:
        import ray

        ip = ray.util.get_node_ip_address()
    except Exception:  # not in a Ray worker, nor a driver: the asking machine itself
        ip = None
    return {
        "host": socket.gethostname(),
        "ip": ip,
        "cpus": os.cpu_count(),
        "python": platform.python_version(),
        "machine": platform.machine(),
        **{name: _version(name) for name in LIBRARIES},
        "code": code_digest()[:16],
        "episodes": hashlib.sha256(json.dumps(episodes, sort_keys=True).encode()).hexdigest()[:16],
        "us_per_step": round(bench_sim(repetitions=1, steps=bench_steps)["us_per_step_median"], 1),
        "seconds": round(time.perf_counter() - t0, 1),
    }


def differences(reference: dict, answer: dict) -> list[str]:
    """What ``answer`` has otherwise than ``reference``, one phrase each ("numpy 2.3.1, not 2.4.6")."""
    return [
        f"{key} {answer.get(key)}, not {reference.get(key)}" for key in SAME if answer.get(key) != reference.get(key)
    ]


@dataclass(frozen=True)
class NodeReport:
    node_id: str
    address: str
    cpus: float
    answer: dict | None
    """The probe's answer; None for a node without CPUs (it takes no evaluations) or one that did not answer."""
    problem: str | None
    """Why the node is not fit to evaluate: no answer, an error, or what differs; None when it is."""

    def as_dict(self) -> dict:
        return {
            "node_id": self.node_id,
            "address": self.address,
            "cpus": self.cpus,
            "answer": self.answer,
            "problem": self.problem,
        }


def check_cluster(timeout: float = 300.0, bench_steps: int = 300) -> tuple[dict, list[NodeReport]]:
    """The asking machine's own probe, and one report per node of the Ray this process is connected to:
    each alive node with CPUs runs ``probe`` in a task pinned to it (never moved to another node); a node
    the cluster has lost is reported dead."""
    import ray
    from ray.util.scheduling_strategies import NodeAffinitySchedulingStrategy

    reference = probe(bench_steps)
    remote = ray.remote(num_cpus=1, max_retries=0)(probe)
    known = sorted(ray.nodes(), key=lambda n: n["NodeManagerAddress"])
    nodes = [n for n in known if n.get("Alive")]
    pending = {}
    reports: dict[str, NodeReport] = {}
    dead = [
        NodeReport(n["NodeID"], n["NodeManagerAddress"], float(n.get("Resources", {}).get("CPU", 0)), None, "dead")
        for n in known
        if not n.get("Alive") and n["NodeManagerAddress"] not in {m["NodeManagerAddress"] for m in nodes}
    ]  # a node that left (a machine that restarted and joined again is alive under a new id)
    for n in nodes:
        cpus = float(n.get("Resources", {}).get("CPU", 0))
        if cpus < 1:
            reports[n["NodeID"]] = NodeReport(n["NodeID"], n["NodeManagerAddress"], cpus, None, None)
            continue
        pinned = NodeAffinitySchedulingStrategy(node_id=n["NodeID"], soft=False)
        pending[remote.options(scheduling_strategy=pinned).remote(bench_steps)] = n
    ready, late = ray.wait(list(pending), num_returns=len(pending), timeout=timeout) if pending else ([], [])
    for ref in ready:
        n = pending[ref]
        cpus = float(n["Resources"]["CPU"])
        try:
            answer = ray.get(ref)
        except Exception as exc:  # the task failed there: say how, in one line
            problem = f"the probe failed there: {type(exc).__name__}: {str(exc).splitlines()[-1] if str(exc) else ''}"
            reports[n["NodeID"]] = NodeReport(n["NodeID"], n["NodeManagerAddress"], cpus, None, problem)
            continue
        differ = differences(reference, answer)
        reports[n["NodeID"]] = NodeReport(
            n["NodeID"], n["NodeManagerAddress"], cpus, answer, "; ".join(differ) if differ else None
        )
    for ref in late:
        ray.cancel(ref, force=True)
        n = pending[ref]
        problem = f"no answer within {timeout:.0f} s (its CPUs busy with a run, or the node unreachable)"
        reports[n["NodeID"]] = NodeReport(
            n["NodeID"], n["NodeManagerAddress"], float(n["Resources"]["CPU"]), None, problem
        )
    return reference, [reports[n["NodeID"]] for n in nodes] + dead
