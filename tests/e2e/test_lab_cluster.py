"""docs/lab-cluster.md, run from its own text: the token, the head, a second machine, the database, the
coordinator and the api, and ``swarmevo cluster check``, each command block as the guide gives it, with its
machines' addresses replaced by loopback ones (127.0.0.N), its fixed ports by free ones (Ray nodes on one
host cannot share ports), its folders by temporary ones and the head's cores by one.

Every process runs with the test's own empty HOME, where the guide's token block writes the tokens."""

import re
import subprocess

import pytest

from tests.e2e.processes import BIN, ROOT, Processes, api_healthy, environment, free_port, wait_until

GUIDE = ROOT / "docs" / "lab-cluster.md"
HEAD, SECOND = "127.0.0.22", "127.0.0.23"
FIXED_PORTS = tuple(range(6380, 6387))


def _blocks() -> dict[str, str]:
    """The guide's command blocks the test runs, by what they do; an install or an output block is left out."""
    found = {}
    for block in re.findall(r"^```\n(.*?)^```", GUIDE.read_text(), flags=re.S | re.M):
        for name, mark in (
            ("tokens", "secrets.token_hex"),
            ("head", "ray start --head"),
            ("second", "ray start --address"),
            ("services", "swarmevo coordinator"),
            ("check", "swarmevo cluster check"),
        ):
            if mark in block:
                found[name] = block
    return found


def _node_ports(text: str, gcs: int) -> str:
    """The block with the head's GCS port, and its node's own ports, all free on this machine."""
    text = text.replace("6379", str(gcs))
    for port in FIXED_PORTS:
        text = re.sub(rf"(?<![0-9]){port}(?![0-9])", str(free_port()), text)
    low = free_port()
    low = max(20000, low - low % 100)  # a worker port range of its own (one port a worker process)
    return text.replace("10002", str(low)).replace("10199", str(low + 60))


def _run(procs: Processes, name: str, script: str, env: dict, timeout: float = 180) -> str:
    proc = procs.start(name, ["bash", "-e", "-c", script], env=env)
    assert proc.wait(timeout=timeout) == 0, procs.log(name)
    return procs.log(name)


def test_the_guide_names_every_step():
    assert set(_blocks()) == {"tokens", "head", "second", "services", "check"}


@pytest.mark.slow
@pytest.mark.ray
def test_the_lab_cluster_guide_runs_as_written(tmp_path):
    blocks = _blocks()
    home = tmp_path / "home"
    home.mkdir()
    srv = tmp_path / "srv"
    srv.mkdir()  # the guide's install step makes it
    api_port = free_port()
    gcs = free_port(HEAD)
    local = {
        "10.0.0.1": HEAD,
        "10.0.0.2": SECOND,
        "/srv/swarmevo": str(srv),
        "--num-cpus=7": "--num-cpus=1",
        "--port 8000": f"--port {api_port}",
        "--expect-nodes 4": "--expect-nodes 2",
    }

    def here(text: str) -> str:
        for old, new in local.items():
            text = text.replace(old, new)
        return text

    env = environment(HOME=str(home), RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER="1")  # several nodes on one host
    procs = Processes(tmp_path)
    try:
        _run(procs, "tokens", here(blocks["tokens"]), env)
        assert len((home / ".swarmevo" / "ray-token").read_text().strip()) == 64
        assert (home / ".swarmevo" / "ray-token").stat().st_mode & 0o777 == 0o600
        _run(procs, "head", _node_ports(here(blocks["head"]), gcs), env)
        second = _node_ports(here(blocks["second"]), gcs).replace(
            "--disable-usage-stats", "--num-cpus=1 --disable-usage-stats"
        )
        _run(procs, "second", second, env)
        _run(procs, "services", here(blocks["services"]).replace("6379", str(gcs)), env)
        base = f"http://127.0.0.1:{api_port}/api/v1"
        wait_until(lambda: api_healthy(base), 120, 0.5, "the api")
        wait_until(lambda: "coordinator " in (srv / "coordinator.log").read_text(), 120, 0.5, "the coordinator")
        assert (srv / "swarmevo.db").is_file()

        out = _run(procs, "check", here(blocks["check"]).replace("6379", str(gcs)), env, timeout=400)
        assert "2 nodes alive, 2 CPUs for evaluations" in out, out
        for address in (HEAD, SECOND):
            assert re.search(rf"{re.escape(address)}\s+1 CPUs .* ok$", out, flags=re.M), out
        assert "PROBLEM" not in out

        # a driver with another token is refused: the guide's token is what lets a machine in
        wrong = environment(HOME=str(tmp_path), RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER="1", RAY_AUTH_TOKEN="0" * 64)
        refused = subprocess.run(
            [
                str(BIN / "swarmevo"),
                "cluster",
                "check",
                "--address",
                f"{HEAD}:{gcs}",
                "--node-ip",
                HEAD,
                "--timeout",
                "30",
            ],
            capture_output=True,
            text=True,
            env=wrong,
            timeout=180,
        )
        assert refused.returncode == 2 and f"cannot join the Ray cluster at {HEAD}:{gcs}" in refused.stderr
    finally:
        procs.stop()
