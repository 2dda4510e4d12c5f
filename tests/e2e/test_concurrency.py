"""Thousands of reads through a real api server while a coordinator writes a run into the same SQLite
file: no "database is locked", no stale or partial generation."""

import threading

import httpx
import pytest

from tests.e2e.processes import BIN, Processes, api_healthy, free_port, wait_until

OVERRIDES = {"generations": 1000, "lam": 4, "steps_subtask": 60, "steps_full": 200, "heldout": 1}
# Far longer than the test waits: the readers stop once 3,000 reads and 20 new generations have landed while
# the run was RUNNING, and then the run is cancelled, so the test holds however fast the world is.
READS = 3000
NEW_GENERATIONS = 20


@pytest.mark.slow
def test_reads_during_writes_are_consistent(tmp_path):
    url = f"sqlite:///{tmp_path / 'c.db'}"
    port = free_port()
    base = f"http://127.0.0.1:{port}/api/v1"
    procs = Processes(tmp_path)
    errors: list[str] = []
    reads = [0]
    generations = [-1, -1]  # the first and the latest count a reader saw
    try:
        procs.start("api", [str(BIN / "swarmevo"), "api", "--database-url", url, "--port", str(port)])
        wait_until(lambda: api_healthy(base), 60, 0.3, "the api")
        posted = httpx.post(
            f"{base}/runs",
            json={"experiment": "single-a", "fitness": "F2", "preset": "smoke", "seed": 2, "overrides": OVERRIDES},
        )
        assert posted.status_code == 201, posted.text
        run = posted.json()
        procs.start(
            "coordinator",
            [str(BIN / "swarmevo"), "coordinator", "--database-url", url, "--workers", "1", "--exit-when-idle"],
        )
        stop = threading.Event()

        def reader(k: int) -> None:
            seen = -1
            with httpx.Client(base_url=base, timeout=30) as client:
                while not stop.is_set():
                    r = client.get(f"/runs/{run['id']}/generations")
                    g = client.get(f"/runs/{run['id']}")
                    reads[0] += 2
                    if r.status_code != 200 or g.status_code != 200:
                        errors.append(f"{r.status_code} {g.status_code} {r.text[:200]} {g.text[:200]}")
                        continue
                    rows = r.json()["data"]
                    if [x["seq"] for x in rows] != list(range(len(rows))):
                        errors.append(f"generations not contiguous: {[x['seq'] for x in rows]}")
                    if any(x["best"] is None or x["evaluations"] != 4 for x in rows):
                        errors.append("a partial generation")
                    if len(rows) < seen:
                        errors.append(f"went back from {seen} to {len(rows)} generations")
                    seen = len(rows)
                    if g.json()["generation"] < len(rows) - 1:
                        errors.append("run progress behind its generations")
                    if g.json()["status"] != "RUNNING":
                        continue
                    if generations[0] < 0:
                        generations[0] = len(rows)
                    generations[1] = max(generations[1], len(rows))
                    if reads[0] >= READS and generations[1] - generations[0] >= NEW_GENERATIONS:
                        stop.set()

        threads = [threading.Thread(target=reader, args=(k,)) for k in range(4)]
        for t in threads:
            t.start()
        try:
            wait_until(stop.is_set, 400, 0.5, "3,000 reads during the run")
        finally:
            stop.set()
            for t in threads:
                t.join()
        assert httpx.post(f"{base}/runs/{run['id']}/cancel", json={}).status_code == 200
        wait_until(
            lambda: httpx.get(f"{base}/runs/{run['id']}").json()["status"] == "CANCELLED", 60, 0.5, "the cancelled run"
        )
    finally:
        procs.stop()
    print(f"{reads[0]} reads during generations {generations[0]}..{generations[1]}")  # shown with pytest -s
    assert not errors, errors[:5]
    assert "locked" not in procs.log("api") + procs.log("coordinator")
