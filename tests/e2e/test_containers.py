"""The compose services as containers of the image the Dockerfile builds, on a Docker daemon of the test's own.
The profile ``postgres`` as containers too: Dockerfile.postgres's server, two api replicas and two
coordinators on it, the first coordinator killed mid-run.

Host networking on loopback addresses (no bridge): the Ray head on 127.0.0.2, a second Ray node on
127.0.0.3, the coordinator (a zero-CPU Ray node and the driver) and the api on 127.0.0.4, each started with
the command docker-compose.yml gives it, and the Ray token in RAY_AUTH_TOKEN as the compose file passes it.
Through the api container, with its token, a smoke run is submitted; its evaluations must run on both Ray
nodes, its champion must download, the image must run as its non-root user, and the SQLite file must land
on the mounted volume.
"""

from __future__ import annotations

import os
import secrets
import shlex

import httpx
import pytest

from tests.e2e import docker_host
from tests.e2e.processes import ROOT, api_healthy, compose_command, free_port, wait_until
from worker.controllers import artefact as art

WHY = docker_host.available()
pytestmark = [pytest.mark.slow, pytest.mark.skipif(WHY is not None and not os.environ.get("CI"), reason=WHY or "")]
OVERRIDES = {"generations": 2, "lam": 4, "steps_subtask": 200, "steps_full": 300}


@pytest.fixture(scope="module")
def image():
    daemon = docker_host.Daemon()
    started_here = not daemon.running()
    daemon.start()
    docker_host.base_image()
    seconds = docker_host.build_image()
    yield seconds
    if started_here:
        daemon.stop()


def _command(service: str, **replace: str) -> list[str]:
    return shlex.split(compose_command(service, **replace))


def _run(name: str, argv: list[str], env: dict, data: str | None = None) -> None:
    args = ["run", "-d", "--name", name, "--network", "host", "--shm-size", "1g"]
    for k, v in env.items():
        args += ["-e", f"{k}={v}"]
    if data:
        args += ["-v", f"{data}:/data"]
    docker_host.docker(*args, docker_host.IMAGE, *argv, timeout=120)


def _logs(name: str) -> str:
    out = docker_host.docker("logs", name, check=False, timeout=60)
    return out.stdout + out.stderr


def _started(name: str, what: str) -> None:
    """Wait for a Ray node container (5 min: a loaded 2-core machine once needed more than 3); on a timeout
    the container's own log says why."""
    try:
        wait_until(lambda: "Ray runtime started" in _logs(name), 300, 1.0, what)
    except TimeoutError as exc:
        raise TimeoutError(f"{exc}; its log ends with:\n{_logs(name)[-3000:]}") from None


def test_the_compose_services_as_containers_run_a_smoke_run_on_both_nodes(image, tmp_path):
    tag = secrets.token_hex(3)
    names = [f"swarmevo-{s}-{tag}" for s in ("ray-head", "ray-worker", "coordinator", "api")]
    head_name, worker_name, coordinator_name, api_name = names
    data = tmp_path / "data"
    data.mkdir()
    os.chown(data, 1000, 1000)  # the image's swarmevo user owns the volume, as a named volume would give it
    port, api_port = free_port("127.0.0.2"), free_port("127.0.0.4")
    head = f"127.0.0.2:{port}"
    token, api_token = secrets.token_hex(32), secrets.token_urlsafe(16)
    ray_env = {
        "RAY_AUTH_TOKEN": token,
        "RAY_USAGE_STATS_ENABLED": "0",
        "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "1",
    }  # several nodes on one host, on purpose
    db = {"SWARMEVO_DATABASE_URL": "sqlite:////data/swarmevo.db", "SWARMEVO_ARTEFACT_DIR": "/data/artefacts"}
    try:
        _run(
            head_name,
            _command(
                "ray-head",
                **{"--node-ip-address=ray-head": "--node-ip-address=127.0.0.2", "--port=6379": f"--port={port}"},
            ),
            ray_env,
        )
        _started(head_name, "the Ray head container")
        _run(
            worker_name,
            [*_command("ray-worker", **{"ray-head:6379": head}), "--node-ip-address=127.0.0.3", "--num-cpus=1"],
            ray_env,
        )
        _started(worker_name, "the Ray worker container")
        _run(
            api_name,
            _command("api", **{"0.0.0.0": "127.0.0.4", "8000": str(api_port)}),
            {**db, "SWARMEVO_API_TOKEN": api_token},
            str(data),
        )
        base = f"http://127.0.0.4:{api_port}/api/v1"
        wait_until(lambda base=base: api_healthy(base), 120, 0.5, "the api container")
        _run(
            coordinator_name,
            _command(
                "coordinator", **{"ray-head:6379": head, "--num-cpus=0": "--num-cpus=0 --node-ip-address=127.0.0.4"}
            ),
            {**ray_env, **db, "RAY_ADDRESS": head, "SWARMEVO_RAY_NODE_IP": "127.0.0.4"},
            str(data),
        )

        auth = {"Authorization": f"Bearer {api_token}"}
        body = {"experiment": "composite", "fitness": "F2", "preset": "smoke", "seed": 21, "overrides": OVERRIDES}
        assert httpx.post(f"{base}/runs", json=body).status_code == 401
        run = httpx.post(f"{base}/runs", json=body, headers=auth).json()

        def finished():
            r = httpx.get(f"{base}/runs/{run['id']}", timeout=5).json()
            return r if r["status"] in ("SUCCEEDED", "FAILED", "CANCELLED") else None

        final = wait_until(finished, 900, 2.0, "the run in the containers")
        assert final["status"] == "SUCCEEDED", _logs(coordinator_name)[-3000:]
        assert "127.0.0.2,127.0.0.3" in _logs(coordinator_name)  # evaluations ran on both Ray nodes

        top = httpx.get(f"{base}/champions", params={"task": "allocation"}).json()["data"][0]
        doc = art.loads(httpx.get(f"http://127.0.0.4:{api_port}{top['artefact_url']}").text)
        assert doc.kind == "composite" and doc.provenance["run_id"] == run["id"]

        for name in (api_name, coordinator_name, head_name):
            user = docker_host.docker("exec", name, "id", "-un", timeout=60).stdout.strip()
            assert user == "swarmevo", (name, user)
        assert (data / "swarmevo.db").is_file() and (data / "swarmevo.db").stat().st_uid == 1000
    finally:
        for name in names:
            docker_host.docker("rm", "-f", name, check=False, timeout=120)


@pytest.fixture(scope="module")
def postgres_image(image):
    docker_host.docker(
        "build",
        "--network",
        "host",
        "-f",
        str(ROOT / "Dockerfile.postgres"),
        "-t",
        "swarmevo-postgres:latest",
        str(ROOT),
        timeout=1800,
    )
    return "swarmevo-postgres:latest"


def test_the_postgres_profile_as_containers_fails_over_to_the_second_coordinator(image, postgres_image, tmp_path):
    """The coordinators here evaluate in process (``--workers 1``) rather than on a Ray cluster: the cluster is
    the test above's; this one is about the database. The api replicas run the compose file's command."""
    tag = secrets.token_hex(3)
    names = {s: f"swarmevo-{s}-{tag}" for s in ("postgres", "api", "api-2", "coordinator", "coordinator-2")}
    password, pg_port = secrets.token_urlsafe(12), free_port("127.0.0.5")
    url = f"postgresql://swarmevo:{password}@127.0.0.5:{pg_port}/swarmevo"
    api_ports = {"api": free_port("127.0.0.4"), "api-2": free_port("127.0.0.6")}
    hosts = {"api": "127.0.0.4", "api-2": "127.0.0.6"}
    try:
        docker_host.docker(
            "run",
            "-d",
            "--name",
            names["postgres"],
            "--network",
            "host",
            "-e",
            f"POSTGRES_PASSWORD={password}",
            "-e",
            "POSTGRES_LISTEN=127.0.0.5",
            "-e",
            f"POSTGRES_PORT={pg_port}",
            postgres_image,
            timeout=120,
        )
        wait_until(lambda: "ready to accept connections" in _logs(names["postgres"]), 120, 0.5, "PostgreSQL")
        bases = []
        for svc in ("api", "api-2"):
            _run(
                names[svc],
                _command("api", **{"0.0.0.0": hosts[svc], "8000": str(api_ports[svc])}),
                {"SWARMEVO_DATABASE_URL": url},
            )
            bases.append(f"http://{hosts[svc]}:{api_ports[svc]}/api/v1")
        for base in bases:
            wait_until(lambda base=base: api_healthy(base), 120, 0.5, "an api replica container")
        assert httpx.get(f"{bases[1]}/health").json()["database"] == "postgresql"

        body = {
            "experiment": "composite",
            "fitness": "F2",
            "preset": "smoke",
            "seed": 29,
            "overrides": {"generations": 6, "lam": 5, "steps_subtask": 300, "steps_full": 400},
        }
        run = httpx.post(f"{bases[0]}/runs", json=body).json()  # no token: loopback only
        assert httpx.get(f"{bases[1]}/runs/{run['id']}").json()["status"] == "QUEUED"
        coordinator = ["swarmevo", "coordinator", "--workers", "1", "--lease-seconds", "3"]
        env = {"RAY_USAGE_STATS_ENABLED": "0", "SWARMEVO_ARTEFACT_DIR": "/tmp/artefacts", "SWARMEVO_DATABASE_URL": url}
        _run(names["coordinator"], coordinator, env)
        state = lambda: httpx.get(f"{bases[1]}/runs/{run['id']}", timeout=5).json()  # noqa: E731
        wait_until(lambda: state()["generation"] >= 2, 600, 0.3, "the first coordinator's generations")
        _run(names["coordinator-2"], coordinator, env)
        wait_until(lambda: "coordinator " in _logs(names["coordinator-2"]), 120, 0.3, "the second coordinator")
        docker_host.docker("kill", names["coordinator"], timeout=60)  # SIGKILL, mid-run
        assert state()["status"] == "RUNNING" and state()["generation"] < state()["generations_total"]

        final = wait_until(
            lambda: (lambda r: r if r["status"] in ("SUCCEEDED", "FAILED", "CANCELLED") else None)(state()),
            900,
            1.0,
            "the run, taken over",
        )
        assert final["status"] == "SUCCEEDED", _logs(names["coordinator-2"])[-3000:]
        assert f"run {run['id']} succeeded" in _logs(names["coordinator-2"])
        first = httpx.get(f"{bases[0]}/champions", params={"task": "allocation"}).json()["data"]
        assert first == httpx.get(f"{bases[1]}/champions", params={"task": "allocation"}).json()["data"]
        assert first and first[0]["run_id"] == run["id"]
        user = docker_host.docker("exec", names["postgres"], "id", "-un", timeout=60).stdout.strip()
        assert user == "postgres"
    finally:
        for name in names.values():
            docker_host.docker("rm", "-f", name, check=False, timeout=120)
