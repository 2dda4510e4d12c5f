"""An imported file is untrusted input: ``champions import`` refuses a provenance field of the wrong type or
an unknown name, in one line naming the file and the field, and stores nothing; and no row already stored
(a database an older swarmevo imported such a file into) can make a list or detail route fail."""

from __future__ import annotations

import copy
import json
import sqlite3
import subprocess

import httpx
import pytest

from tests.e2e.processes import BIN, ROOT, Processes, api_healthy, environment, free_port, wait_until

SHIPPED = ROOT / "docs" / "results" / "small" / "champions" / "single-a-F2.json"
XSS = "<img src=x onerror=alert(1)>"
HOSTILE = {
    "string-seed": (("experiment", "seed"), "7", "provenance.experiment.seed"),
    "string-overrides": (("experiment", "overrides"), "lam=3", "provenance.experiment.overrides"),
    "integer-preset": (("experiment", "preset"), 5, "provenance.experiment.preset"),
    "unknown-fitness": (("experiment", "fitness"), XSS, "provenance.experiment.fitness"),
    "unknown-override": (("experiment", "overrides"), {"lamda": 3}, "provenance.experiment.overrides.lamda"),
    "bad-override-value": (("experiment", "overrides"), {"lam": "many"}, "provenance.experiment.overrides.lam"),
    "list-experiment": (("experiment",), [], "provenance.experiment"),
    "text-heldout-fitness": (("heldout", "fitness"), "high", "provenance.heldout.fitness"),
    "number-run-id": (("run_id",), 12, "provenance.run_id"),
}


def _hostile(tmp_path, name: str):
    (keys, value, _field) = HOSTILE[name]
    doc = json.loads(SHIPPED.read_text())
    target = doc["provenance"]
    for k in keys[:-1]:
        target = target.setdefault(k, {})
    target[keys[-1]] = copy.deepcopy(value)
    path = tmp_path / f"{name}.json"
    path.write_text(json.dumps(doc))
    return path


def _import(url: str, *files) -> subprocess.CompletedProcess:
    return subprocess.run(
        [str(BIN / "swarmevo"), "champions", "import", *map(str, files), "--database-url", url],
        capture_output=True,
        text=True,
        env=environment(),
        timeout=120,
    )


@pytest.mark.slow
def test_hostile_provenance_is_refused_naming_the_file_and_the_field(tmp_path):
    url = f"sqlite:///{tmp_path / 'h.db'}"
    assert _import(url, SHIPPED).returncode == 0
    for name, (_keys, _value, field) in HOSTILE.items():
        path = _hostile(tmp_path, name)
        out = _import(url, SHIPPED, path)  # checked before the first is imported: nothing of the call lands
        lines = out.stderr.strip().splitlines()
        assert out.returncode == 2 and len(lines) == 1, (name, out.stderr)
        assert str(path) in lines[0] and field in lines[0], (name, lines[0])
        assert len(lines[0]) < 600 and XSS not in lines[0], lines[0]
    conn = sqlite3.connect(tmp_path / "h.db")
    assert conn.execute("select count(*) from champions").fetchone()[0] == 1
    conn.close()


@pytest.mark.slow
def test_no_stored_row_makes_a_route_fail(tmp_path):
    db = tmp_path / "old.db"
    url = f"sqlite:///{db}"
    assert _import(url, SHIPPED).returncode == 0
    # what an older swarmevo stored for hostile files: the run's spec and the champion's fields, unchecked
    conn = sqlite3.connect(db)
    (run_id,) = conn.execute("select id from runs").fetchone()
    conn.execute(
        "update runs set spec = ? where id = ?",
        (
            json.dumps(
                {"experiment": 7, "fitness": XSS, "preset": 5, "seed": "7", "overrides": "lam=3", "reference": "x"}
            ),
            run_id,
        ),
    )
    conn.execute("update champions set heldout = ?, experiment = ?", (json.dumps("high"), XSS))
    conn.commit()
    conn.close()
    procs = Processes(tmp_path)
    try:
        port = free_port()
        procs.start("api", [str(BIN / "swarmevo"), "api", "--database-url", url, "--port", str(port)])
        base = f"http://127.0.0.1:{port}/api/v1"
        wait_until(lambda: api_healthy(base), 60, 0.25, "the api")
        champion = httpx.get(f"{base}/champions", timeout=10)
        assert champion.status_code == 200, champion.text
        cid = champion.json()["data"][0]["id"]
        for path in (
            "/runs",
            f"/runs/{run_id}",
            f"/runs/{run_id}/generations",
            "/champions",
            f"/champions/{cid}",
            f"/champions/{cid}/artefact",
            "/metrics",
            "/health",
            "/names",
            "/presets",
            f"/champions?experiment={XSS}",
            "/runs?status=SUCCEEDED",
        ):
            r = httpx.get(base + path, timeout=10)
            assert r.status_code < 500, (path, r.status_code, r.text[:300])
        assert "Traceback" not in procs.log("api")
    finally:
        procs.stop()
