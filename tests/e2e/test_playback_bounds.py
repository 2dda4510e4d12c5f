"""Replays and videos are bounded work, against a real ``swarmevo serve --demo`` whose demo run keeps the
cores busy: a request answers within 10 s (the result, or 202 with a URL to poll); a repeated one comes
from the cache; one more than the slots gets 503 with Retry-After; one past its time bound is stopped."""

from __future__ import annotations

import time

import httpx
import pytest

from tests.e2e.processes import BIN, Processes, api_healthy, environment, free_port, wait_until

REPLAY = {"seed": 11, "steps": 6000, "every": 20}


def _poll(base: str, r: httpx.Response, timeout: float = 240) -> httpx.Response:
    end = time.monotonic() + timeout
    while r.status_code == 202 and time.monotonic() < end:
        time.sleep(0.5)
        r = httpx.get(base.removesuffix("/api/v1") + r.headers["location"], timeout=10)
    return r


@pytest.fixture(scope="module")
def busy_server(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("playback")
    url = f"sqlite:///{tmp / 'p.db'}"
    procs = Processes(tmp)
    bases = {}
    try:
        port = free_port()
        procs.start(
            "serve",
            [str(BIN / "swarmevo"), "serve", "--demo", "--database-url", url, "--port", str(port), "--workers", "1"],
            env=environment(SWARMEVO_MAX_PLAYBACKS="1", SWARMEVO_PLAYBACK_WAIT_SECONDS="3"),
        )
        bases["serve"] = f"http://127.0.0.1:{port}/api/v1"
        wait_until(lambda: api_healthy(bases["serve"]), 90, 0.25, "the service")
        wait_until(
            lambda: httpx.get(f"{bases['serve']}/runs", timeout=10).json()["data"][0]["status"] == "RUNNING",
            60,
            0.5,
            "the demo run to evaluate",
        )
        port = free_port()
        procs.start(
            "strict",
            [str(BIN / "swarmevo"), "api", "--database-url", url, "--port", str(port)],
            env=environment(SWARMEVO_PLAYBACK_TIME_LIMIT_SECONDS="0.05", SWARMEVO_PLAYBACK_WAIT_SECONDS="1"),
        )
        # 0.05 s: a 6000-step replay takes more than 0.25 s of stepping alone, on any machine this runs on
        bases["strict"] = f"http://127.0.0.1:{port}/api/v1"
        wait_until(lambda: api_healthy(bases["strict"]), 60, 0.25, "the strict api")
        port = free_port()
        procs.start(
            "slots",
            [str(BIN / "swarmevo"), "api", "--database-url", url, "--port", str(port)],
            env=environment(SWARMEVO_MAX_PLAYBACKS="1", SWARMEVO_PLAYBACK_WAIT_SECONDS="0"),
        )
        bases["slots"] = f"http://127.0.0.1:{port}/api/v1"
        wait_until(lambda: api_healthy(bases["slots"]), 60, 0.25, "the api with one slot")
        champions = httpx.get(f"{bases['serve']}/champions", params={"task": "allocation"}, timeout=10).json()["data"]
        yield bases, champions[0]["id"]
    finally:
        procs.stop()


@pytest.mark.slow
def test_a_replay_answers_within_10_s_while_a_run_evaluates_and_repeats_from_the_cache(busy_server):
    bases, cid = busy_server
    base = bases["serve"]
    t0 = time.monotonic()
    first = httpx.post(f"{base}/champions/{cid}/replays", json=REPLAY, timeout=30)
    answered = time.monotonic() - t0
    assert first.status_code in (200, 202) and answered < 10, (first.status_code, answered)
    done = _poll(base, first)
    total = time.monotonic() - t0
    assert done.status_code == 200, done.text[:300]
    print(
        f"replay of 6000 steps beside a running evaluation: answered in {answered:.1f} s "
        f"({first.status_code}), result after {total:.1f} s"
    )
    t0 = time.monotonic()
    again = httpx.post(f"{base}/champions/{cid}/replays", json=REPLAY, timeout=30)
    assert again.status_code == 200 and again.headers["x-swarmevo-cache"] == "hit"
    assert time.monotonic() - t0 < 1.0 and again.json() == done.json()


@pytest.mark.slow
def test_one_more_than_the_slots_gets_503_with_retry_after(busy_server):
    bases, cid = busy_server
    base = bases["slots"]  # one slot, and no wait: every request not in the cache answers 202 at once
    first = httpx.post(f"{base}/champions/{cid}/replays", json={**REPLAY, "seed": 12}, timeout=30)
    assert first.status_code == 202 and first.headers["location"].startswith("/api/v1/playbacks/"), first.text
    second = httpx.post(f"{base}/champions/{cid}/videos", json={**REPLAY, "seed": 13, "every": 60}, timeout=30)
    assert second.status_code == 503 and second.headers.get("retry-after"), second.text
    # the same request as the one in flight joins it instead of taking a slot
    same = httpx.post(f"{base}/champions/{cid}/replays", json={**REPLAY, "seed": 12}, timeout=30)
    assert same.status_code in (200, 202)
    assert _poll(base, first).status_code == 200


@pytest.mark.slow
def test_a_replay_past_its_time_bound_is_stopped(busy_server):
    bases, cid = busy_server
    r = httpx.post(f"{bases['strict']}/champions/{cid}/replays", json={**REPLAY, "seed": 14}, timeout=30)
    r = _poll(bases["strict"], r, 60)
    assert r.status_code == 504 and "longer than this server allows" in r.json()["detail"], r.text
