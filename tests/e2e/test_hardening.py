"""Bad and hostile requests against a real ``swarmevo api`` (uvicorn) on loopback: each case a regression
check of the hardening issue, with what the server must answer."""

from __future__ import annotations

import json
import subprocess
import time

import httpx
import pytest

from tests.e2e.processes import BIN, Processes, api_healthy, environment, free_port, wait_until

TOKEN = "hardening-token"


@pytest.fixture(scope="module")
def servers(tmp_path_factory):
    """Two apis on one database: one without a token, one with."""
    tmp = tmp_path_factory.mktemp("hardening")
    url = f"sqlite:///{tmp / 'h.db'}"
    subprocess.run([str(BIN / "swarmevo"), "db", "upgrade", "--database-url", url], check=True, env=environment())
    procs = Processes(tmp)
    bases = {}
    try:
        for name, env in (
            ("open", environment(SWARMEVO_MAX_STREAMS="2")),
            ("guarded", environment(SWARMEVO_API_TOKEN=TOKEN)),
        ):
            port = free_port()
            procs.start(name, [str(BIN / "swarmevo"), "api", "--database-url", url, "--port", str(port)], env=env)
            bases[name] = f"http://127.0.0.1:{port}/api/v1"
        for base in bases.values():
            wait_until(lambda base=base: api_healthy(base), 60, 0.25, "the api")
        yield bases
    finally:
        procs.stop()


RUN = {"experiment": "single-b", "fitness": "F2", "preset": "smoke", "seed": 1}
AUTH = {"Authorization": f"Bearer {TOKEN}"}


def test_a_tokenless_server_answers_loopback_host_names_only(servers):
    base = servers["open"]
    assert httpx.get(f"{base}/health", headers={"Host": "attacker.example"}).status_code == 400
    r = httpx.post(f"{base}/runs", json=RUN, headers={"Host": "attacker.example"})
    assert r.status_code == 400 and "loopback" in r.json()["detail"]
    for host in ("localhost", "127.0.0.1:8000", "[::1]:8000"):
        assert httpx.get(f"{base}/health", headers={"Host": host}).status_code == 200, host
    # with a token the server may be reached under any name (it listens beyond loopback then)
    assert httpx.get(f"{servers['guarded']}/health", headers={"Host": "swarmevo.example"}).status_code == 200


def test_a_cross_site_form_cannot_submit_or_cancel(servers):
    base = servers["open"]
    form = {"Content-Type": "application/x-www-form-urlencoded"}
    r = httpx.post(f"{base}/runs", content="experiment=composite&fitness=F1", headers=form)
    assert r.status_code == 415 and "application/json" in r.json()["detail"]
    run = httpx.post(f"{base}/runs", json=RUN).json()
    assert httpx.post(f"{base}/runs/{run['id']}/cancel", headers=form).status_code == 415
    assert httpx.post(f"{base}/runs/{run['id']}/cancel").status_code == 415  # no content type at all
    assert httpx.post(f"{base}/runs/{run['id']}/cancel", json={}).json()["status"] == "CANCELLED"


def test_a_large_body_gets_413_at_once_and_the_server_stays_responsive(servers):
    base = servers["guarded"]
    huge = json.dumps({f"k{i}": i for i in range(300_000)})  # 4.9 MB, as the probe sent
    t0 = time.monotonic()
    r = httpx.post(f"{base}/champions/1/replays", content=huge, headers={**AUTH, "Content-Type": "application/json"})
    assert r.status_code == 413 and time.monotonic() - t0 < 2.0
    assert len(r.content) < 1000
    # without the token: 401, before a byte of the body is read
    r = httpx.post(f"{base}/champions/1/replays", content=huge, headers={"Content-Type": "application/json"})
    assert r.status_code == 401

    def chunks():  # no Content-Length: counted while read
        for _ in range(40):
            yield b" " * 65536

    r = httpx.post(f"{base}/runs", content=chunks(), headers={**AUTH, "Content-Type": "application/json"})
    assert r.status_code == 413
    assert httpx.get(f"{base}/health", timeout=2).status_code == 200


def test_validation_errors_name_the_fields_without_echoing_the_input(servers):
    base = servers["guarded"]
    body = {"experiment": "x" * 100_000, "fitness": "y" * 100_000, **{f"extra{i}": "z" * 1000 for i in range(200)}}
    r = httpx.post(f"{base}/runs", json=body, headers=AUTH)
    assert r.status_code == 422
    assert len(r.content) < 10_000 and "xxxxxxxx" not in r.text
    detail = r.json()["detail"]
    assert any(e["loc"][-1] == "experiment" for e in detail) and "more errors" in detail[-1]["msg"]


def test_replays_need_the_token_and_are_bounded(servers):
    base = servers["guarded"]
    r = httpx.post(f"{base}/champions/1/replays", json={"seed": 1, "steps": 100})
    assert r.status_code == 401
    for body, field in (
        ({"seed": 1, "steps": 12_000, "every": 20}, "steps"),
        ({"seed": 1, "steps": 6000, "every": 1}, "every"),
        ({"seed": 1, "every": 5}, "every"),
    ):
        r = httpx.post(f"{base}/champions/1/replays", json=body, headers=AUTH)
        assert r.status_code == 422 and field in r.text, (body, r.text)


def test_a_run_beyond_the_world_step_cap_is_refused_naming_the_setting(servers):
    body = {**RUN, "preset": "paper", "overrides": {"lam": 1000, "generations": 1000, "episodes": 20}}
    r = httpx.post(f"{servers['guarded']}/runs", json=body, headers=AUTH)
    assert r.status_code == 422 and "SWARMEVO_MAX_RUN_WORLD_STEPS" in r.text
    assert httpx.post(f"{servers['guarded']}/runs", json={**RUN, "preset": "paper"}, headers=AUTH).status_code == 201


@pytest.mark.parametrize("token", ["", " ", "\t\n"])
def test_a_blank_token_is_refused_in_one_line(token, tmp_path):
    out = subprocess.run(
        [str(BIN / "swarmevo"), "api", "--host", "0.0.0.0", "--database-url", f"sqlite:///{tmp_path / 'b.db'}"],
        capture_output=True,
        text=True,
        timeout=60,
        env=environment(SWARMEVO_API_TOKEN=token),
    )
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "SWARMEVO_API_TOKEN" in lines[0] and "blank" in lines[0], out.stderr


def test_serve_on_a_port_in_use_fails_before_it_queues_anything(tmp_path):
    import socket as sockets

    busy = sockets.socket()
    busy.bind(("127.0.0.1", 0))
    busy.listen()
    url = f"sqlite:///{tmp_path / 's.db'}"
    try:
        out = subprocess.run(
            [
                str(BIN / "swarmevo"),
                "serve",
                "--demo",
                "--workers",
                "1",
                "--database-url",
                url,
                "--port",
                str(busy.getsockname()[1]),
            ],
            capture_output=True,
            text=True,
            timeout=120,
            env=environment(),
        )
    finally:
        busy.close()
    assert out.returncode == 2 and "cannot listen on 127.0.0.1" in out.stderr, out.stderr
    from storage.engine import make_engine
    from storage.repository import SqlRepository

    engine = make_engine(url)
    with engine.connect() as conn:  # nothing was queued: no schema, or no run in it
        tables = conn.exec_driver_sql("SELECT name FROM sqlite_master WHERE type='table'").scalars().all()
    assert "runs" not in tables or SqlRepository(engine).list_runs(limit=10)[1] == 0


def test_event_streams_are_capped_with_503_and_retry_after(servers):
    base = servers["open"]
    run = httpx.post(f"{base}/runs", json=RUN).json()  # queued, never run here: its stream never ends
    url = f"{base}/runs/{run['id']}/events"
    with httpx.Client(timeout=10) as a, httpx.Client(timeout=10) as b, httpx.Client(timeout=10) as c:
        with a.stream("GET", url) as first, b.stream("GET", url) as second:
            assert first.status_code == second.status_code == 200
            third = c.get(url)
            assert third.status_code == 503 and third.headers["retry-after"] == "5"
            assert "SWARMEVO_MAX_STREAMS" in third.json()["detail"]
            assert c.get(f"{base}/runs", timeout=5).status_code == 200  # the rest of the api still answers
        # both closed: a stream opens again (the count went down when the clients left)
        again = wait_until(lambda: _opens(url), 20, 0.5, "a stream after the others closed")
        assert again


def _opens(url: str) -> bool:
    with httpx.Client(timeout=10) as client, client.stream("GET", url) as r:
        return r.status_code == 200


def test_head_answers_like_get_without_the_body(servers):
    base = servers["open"]
    for path in ("/health", "/runs", "/champions", "/names"):
        got = httpx.get(f"{base}{path}")
        head = httpx.head(f"{base}{path}")
        assert head.status_code == got.status_code == 200, path
        assert head.content == b"" and head.headers["content-type"] == got.headers["content-type"], path
        assert head.headers["content-length"] == got.headers["content-length"], path
    assert httpx.head(f"{base}/runs/no-such-run").status_code == 404


def test_4xx_replies_echo_at_most_200_characters_of_the_input(servers):
    base = servers["open"]
    huge = "x" * 100_000
    for body in ({**RUN, "overrides": {"strategy": huge}}, {**RUN, "overrides": {huge: 1}}):
        r = httpx.post(f"{base}/runs", json=body)
        assert r.status_code == 422 and len(r.content) < 1200 and huge[:201] not in r.text, r.text[:300]
    r = httpx.get(f"{base}/runs/{'y' * 5000}")
    assert r.status_code == 404 and len(r.content) < 600, r.text[:300]


def test_status_of_an_unknown_or_odd_run_id_is_one_line(servers):
    base = servers["open"].removesuffix("/api/v1")
    for run_id in ("no-such-run", "../champions", "a/b?c=d#e"):
        out = subprocess.run(
            [str(BIN / "swarmevo"), "status", run_id, "--server", base],
            capture_output=True,
            text=True,
            env=environment(),
            timeout=60,
        )
        lines = out.stderr.strip().splitlines()
        assert out.returncode == 2 and len(lines) == 1 and "no run" in lines[0], (run_id, out.stderr)


@pytest.mark.parametrize(
    "url", ["sqlite:///file:x?mode=memory&uri=true", "sqlite:///:memory:", "sqlite:///file::memory:?cache=shared"]
)
def test_in_memory_urls_are_refused_by_the_service_and_by_db_upgrade(url):
    for command in (["db", "upgrade"], ["coordinator", "--exit-when-idle"]):
        out = subprocess.run(
            [str(BIN / "swarmevo"), *command, "--database-url", url],
            capture_output=True,
            text=True,
            env=environment(),
            timeout=60,
        )
        assert out.returncode == 2 and "in-memory" in out.stderr, (command, out.stderr)


def test_results_serve_reports_and_never_a_database(servers):
    root = servers["open"].removesuffix("/api/v1")
    assert httpx.get(f"{root}/results/small/README.md").status_code == 200
    for path in ("/results/small/runs-f2/comparison.db", "/results/small/runs-f2/comparison.db-wal"):
        assert httpx.get(f"{root}{path}").status_code == 404, path
        assert httpx.head(f"{root}{path}").status_code == 404, path
