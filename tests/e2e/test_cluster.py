"""docker-compose.yml without Docker: its commands as plain processes on loopback addresses.

A Ray head on 127.0.0.2 and a second node on 127.0.0.3, the coordinator and the api each started with the
command the compose file gives them; a smoke experiment submitted over HTTP runs on both nodes; a node and
a driver with the wrong Ray token are refused while it runs; then the second node is killed
mid-generation, and the run still ends with exactly the champions of an uninterrupted in-process run with
the same seed.

Every process runs with its own empty HOME and the cluster's token in RAY_AUTH_TOKEN, as the compose file
gives it, so nothing depends on a ~/.ray/auth_token that an earlier local Ray may have left on the machine.
"""

import secrets
import shlex
import signal
import subprocess
from concurrent.futures import ThreadPoolExecutor

import httpx
import numpy as np
import pytest

from services.run.evaluators import LocalEvaluator
from services.run.experiment import ExperimentSpec
from services.run.pipeline import run_experiment
from tests.e2e.processes import BIN, Processes, api_healthy, compose_command, environment, free_port, wait_until
from worker.controllers import artefact as art

OVERRIDES = {"generations": 4, "lam": 6, "steps_subtask": 300, "steps_full": 400}
TOKEN = "cluster-test-token"


def _compose_command(service: str, **replace: str) -> list[str]:
    argv = shlex.split(compose_command(service, **replace))
    return argv if argv[0] == "sh" else [str(BIN / argv[0]), *argv[1:]]  # sh finds both on PATH


# Several Ray nodes on one machine: each gets its own loopback address, and Ray must be told that a
# multi-node cluster on one host is intended.
CLUSTER = {"RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "1"}


def _ray_nodes(address: str, ray_env: dict) -> int:
    out = subprocess.run(
        [str(BIN / "ray"), "status", f"--address={address}"],
        capture_output=True,
        text=True,
        env=environment(**ray_env),
        timeout=60,
    )
    active = out.stdout.split("Active:")[-1].split("Pending:")[0] if "Active:" in out.stdout else ""
    return sum(1 for line in active.splitlines() if line.strip().startswith("1 node_"))


@pytest.mark.slow
@pytest.mark.ray
def test_compose_services_as_processes_across_two_nodes_survive_losing_one(tmp_path):
    port = free_port("127.0.0.2")
    head = f"127.0.0.2:{port}"
    api_port = free_port()
    data = f"{tmp_path}/"
    home = tmp_path / "home"  # no ~/.ray in it: the token comes from the environment only
    home.mkdir()
    ray_env = {**CLUSTER, "HOME": str(home), "RAY_AUTH_TOKEN": secrets.token_hex(32)}
    procs = Processes(tmp_path)
    try:
        procs.start(
            "ray-head",
            _compose_command(
                "ray-head",
                **{"--node-ip-address=ray-head": "--node-ip-address=127.0.0.2", "--port=6379": f"--port={port}"},
            ),
            env=environment(**ray_env),
        )
        wait_until(lambda: _ray_nodes(head, ray_env) >= 1, 90, 1.0, "the Ray head")
        worker = _compose_command("ray-worker", **{"ray-head:6379": head})
        procs.start("ray-worker", [*worker, "--node-ip-address=127.0.0.3", "--num-cpus=1"], env=environment(**ray_env))
        wait_until(lambda: _ray_nodes(head, ray_env) >= 2, 90, 1.0, "the second Ray node")

        db = {"SWARMEVO_DATABASE_URL": f"sqlite:///{data}swarmevo.db"}  # as the compose file passes it
        procs.start(
            "api",
            _compose_command("api", **{"0.0.0.0": "127.0.0.1", "8000": str(api_port)}),
            env=environment(SWARMEVO_API_TOKEN=TOKEN, **db),
        )
        base = f"http://127.0.0.1:{api_port}/api/v1"
        wait_until(lambda: api_healthy(base), 60, 0.5, "the api")
        procs.start(
            "coordinator",
            _compose_command(
                "coordinator", **{"ray-head:6379": head, "--num-cpus=0": "--num-cpus=0 --node-ip-address=127.0.0.4"}
            ),
            env=environment(RAY_ADDRESS=head, SWARMEVO_RAY_NODE_IP="127.0.0.4", **ray_env, **db),
        )

        auth = {"Authorization": f"Bearer {TOKEN}"}
        body = {"experiment": "composite", "fitness": "F2", "preset": "smoke", "seed": 13, "overrides": OVERRIDES}
        assert httpx.post(f"{base}/runs", json=body).status_code == 401
        run = httpx.post(f"{base}/runs", json=body, headers=auth).json()

        # Tasks ran on both nodes …
        wait_until(lambda: "127.0.0.2,127.0.0.3" in procs.log("coordinator"), 360, 0.5, "a batch on both nodes")
        # A node and a driver with another token try to join while the run goes on; they must be refused,
        # and the run must end as an uninterrupted one would (checked below).
        wrong = environment(**{**ray_env, "RAY_AUTH_TOKEN": secrets.token_hex(32)})
        intruders = ThreadPoolExecutor(max_workers=2)
        node = intruders.submit(
            subprocess.run,
            [
                str(BIN / "ray"),
                "start",
                f"--address={head}",
                "--node-ip-address=127.0.0.5",
                "--num-cpus=1",
                "--disable-usage-stats",
            ],
            capture_output=True,
            text=True,
            env=wrong,
            timeout=120,
        )
        driver = intruders.submit(
            subprocess.run,
            [str(BIN / "python"), "-c", f"import ray; ray.init(address='{head}')"],
            capture_output=True,
            text=True,
            env=wrong,
            timeout=120,
        )
        # … then the second node dies in the middle of a generation.
        done = httpx.get(f"{base}/runs/{run['id']}").json()["generation"]
        wait_until(
            lambda: httpx.get(f"{base}/runs/{run['id']}").json()["generation"] > done, 120, 0.2, "the next generation"
        )
        procs.kill("ray-worker", signal.SIGKILL)
        killed_at = httpx.get(f"{base}/runs/{run['id']}").json()["generation"]
        assert killed_at < 16

        final = wait_until(lambda: _finished(base, run["id"]), 600, 1.0, "the run to finish")
        assert final["status"] == "SUCCEEDED", procs.log("coordinator")[-3000:]
        for refused in (node.result(), driver.result()):
            assert refused.returncode != 0 and "InvalidAuthToken" in refused.stdout + refused.stderr, refused.stderr
        intruders.shutdown()
    finally:
        procs.stop()

    reference = run_experiment(ExperimentSpec.make("composite", "F2", "smoke", 13, OVERRIDES), LocalEvaluator())
    from storage.engine import make_engine
    from storage.repository import SqlRepository

    repo = SqlRepository(make_engine(f"sqlite:///{data}swarmevo.db"))
    for stage, outcome in reference.items():
        stored = art.loads(repo.artefact(repo.champion_of(run["id"], stage).artefact_sha256))
        assert np.array_equal(stored.genome, outcome.champion.genome), stage
        assert stored.provenance["heldout"] == outcome.heldout


def _finished(base: str, run_id: str):
    run = httpx.get(f"{base}/runs/{run_id}", timeout=5).json()
    return run if run["status"] in ("SUCCEEDED", "FAILED", "CANCELLED") else None
