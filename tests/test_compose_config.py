"""docker-compose.yml as Debian's docker-compose reads it: valid with the two tokens set, refused without
either one, with a message that says how to make it."""

import os
import shutil
import subprocess

import pytest

from tests.e2e.processes import ROOT

COMPOSE = shutil.which("docker-compose")
pytestmark = pytest.mark.skipif(
    COMPOSE is None and not os.environ.get("CI"), reason="docker-compose is installed by `make test` (Debian's package)"
)


def _config(*flags: str, **env: str) -> subprocess.CompletedProcess:
    clean = {
        k: v
        for k, v in os.environ.items()
        if k not in ("RAY_AUTH_TOKEN", "SWARMEVO_API_TOKEN", "SWARMEVO_DATABASE_URL", "POSTGRES_PASSWORD")
    }
    return subprocess.run(
        [COMPOSE or "docker-compose", "-f", str(ROOT / "docker-compose.yml"), *flags, "config"],
        capture_output=True,
        text=True,
        env={**clean, **env},
        timeout=60,
    )


def test_the_compose_file_is_valid_with_both_tokens_and_every_ray_process_gets_the_ray_token():
    out = _config(RAY_AUTH_TOKEN="a" * 64, SWARMEVO_API_TOKEN="t0ken")
    assert out.returncode == 0, out.stderr
    import yaml

    services = yaml.safe_load(out.stdout)["services"]
    for name in ("ray-head", "ray-worker", "coordinator"):
        assert services[name]["environment"]["RAY_AUTH_TOKEN"] == "a" * 64, name
    assert services["api"]["environment"]["SWARMEVO_API_TOKEN"] == "t0ken"
    assert "RAY_AUTH_TOKEN" not in services["api"]["environment"]  # the api is no Ray node


@pytest.mark.parametrize(
    "missing, hint", [("RAY_AUTH_TOKEN", "secrets.token_hex"), ("SWARMEVO_API_TOKEN", "SWARMEVO_API_TOKEN")]
)
def test_the_compose_file_is_refused_without_a_token_and_says_how_to_make_it(missing, hint):
    env = {"RAY_AUTH_TOKEN": "a" * 64, "SWARMEVO_API_TOKEN": "t0ken"}
    del env[missing]
    out = _config(**env)
    assert out.returncode != 0
    assert f"set {missing}" in out.stderr and hint in out.stderr, out.stderr


def test_the_postgres_profile_puts_both_replicas_and_both_coordinators_on_the_server():
    import yaml

    url = "postgresql://swarmevo:pw@postgres:5432/swarmevo"
    out = _config(
        "--profile",
        "postgres",
        RAY_AUTH_TOKEN="a" * 64,
        SWARMEVO_API_TOKEN="t0ken",
        POSTGRES_PASSWORD="pw",
        SWARMEVO_DATABASE_URL=url,
    )
    assert out.returncode == 0, out.stderr
    services = yaml.safe_load(out.stdout)["services"]
    assert services["postgres"]["environment"]["POSTGRES_PASSWORD"] == "pw"
    assert services["postgres"]["build"]["dockerfile"] == "Dockerfile.postgres"
    for name in ("api", "api-2", "coordinator", "coordinator-2"):
        assert services[name]["environment"]["SWARMEVO_DATABASE_URL"] == url
        assert "pw" not in services[name]["command"] and "--database-url" not in services[name]["command"], name
    assert services["api-2"]["ports"] == ["127.0.0.1:8001:8000/tcp"]  # loopback only, as the first one's
    assert "postgres" in services["api-2"]["depends_on"] and "postgres" in services["coordinator-2"]["depends_on"]
    assert services["coordinator-2"]["environment"]["RAY_AUTH_TOKEN"] == "a" * 64

    default = yaml.safe_load(_config(RAY_AUTH_TOKEN="a" * 64, SWARMEVO_API_TOKEN="t0ken").stdout)["services"]
    for name in ("api", "coordinator"):  # without the URL: SQLite on the volume, as before
        assert default[name]["environment"]["SWARMEVO_DATABASE_URL"] == "sqlite:////data/swarmevo.db"
