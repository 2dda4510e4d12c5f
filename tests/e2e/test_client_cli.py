"""The CLI client against a real server: submit, status, runs, champions, download."""

import json
import subprocess
from pathlib import Path

import pytest

from tests.e2e.processes import BIN, Processes, environment, free_port, wait_until
from worker.controllers import artefact as art


def cli(*args: str, token: str | None = "tok") -> subprocess.CompletedProcess:
    env = environment()
    env.pop("SWARMEVO_API_TOKEN", None)
    if token:
        env["SWARMEVO_API_TOKEN"] = token
    return subprocess.run([str(BIN / "swarmevo"), *args], capture_output=True, text=True, env=env, timeout=120)


@pytest.mark.slow
def test_submit_follow_and_download_through_the_cli(tmp_path):
    url = f"sqlite:///{tmp_path / 'cli.db'}"
    port = free_port()
    server = f"http://127.0.0.1:{port}"
    procs = Processes(tmp_path)
    try:
        procs.start(
            "api",
            [str(BIN / "swarmevo"), "api", "--database-url", url, "--port", str(port)],
            env=environment(SWARMEVO_API_TOKEN="tok"),
        )
        wait_until(lambda: cli("runs", "--server", server).returncode == 0, 60, 0.5, "the api")
        denied = cli("submit", "--server", server, "--experiment", "single-b", "--fitness", "F1", token="bad")
        assert denied.returncode == 2 and "401" in denied.stderr
        out = cli(
            "submit",
            "--server",
            server,
            "--experiment",
            "single-b",
            "--fitness",
            "F1",
            "--seed",
            "5",
            "--set",
            "lam=5",
            "--name",
            "lab-run-5",
            "--json",
        )
        assert out.returncode == 0, out.stderr
        run_id = json.loads(out.stdout)["id"]
        bad = cli("submit", "--server", server, "--experiment", "single-b", "--fitness", "F1", "--set", "lam=0")
        assert bad.returncode == 2 and "lam" in bad.stderr
        paper = Path(__file__).resolve().parents[2] / "experiments" / "paper" / "single-a-F2.yaml"
        doc = cli("submit", str(paper), "--server", server, "--preset", "smoke", "--set", "steps_full=40", "--json")
        assert doc.returncode == 0, doc.stderr
        doc_run = json.loads(doc.stdout)["id"]
        broken = tmp_path / "broken.yaml"
        broken.write_text(paper.read_text().replace("fitness: F2", "fitness: F_xy"))
        refused = cli("submit", str(broken), "--server", server)
        assert refused.returncode == 2 and "body.document.tree.fitness: unknown term 'F_xy'" in refused.stderr
        procs.start(
            "coordinator",
            [str(BIN / "swarmevo"), "coordinator", "--database-url", url, "--workers", "1", "--exit-when-idle"],
            env=environment(SWARMEVO_ARTEFACT_DIR=str(tmp_path / "art")),
        )
        wait_until(lambda: "SUCCEEDED" in cli("status", run_id, "--server", server).stdout, 180, 0.5, "the run")
        listed = cli("runs", "--server", server, "--status", "SUCCEEDED").stdout
        assert any(run_id in line and "lab-run-5" in line for line in listed.splitlines()), listed  # its --name
        wait_until(lambda: "SUCCEEDED" in cli("status", doc_run, "--server", server).stdout, 180, 0.5, "the document")
        champs = json.loads(cli("champions", "--server", server, "--task", "single-b", "--json").stdout)
        assert champs["count"] == 1
        of_run = json.loads(cli("champions", "--server", server, "--run", run_id, "--json").stdout)
        assert [c["run_id"] for c in of_run["data"]] == [run_id]
        of_document = json.loads(cli("champions", "--server", server, "--run", doc_run, "--json").stdout)
        assert of_document["count"] >= 1 and {c["run_id"] for c in of_document["data"]} == {doc_run}
        target = tmp_path / "champion.json"
        got = cli("download", str(champs["data"][0]["id"]), "--server", server, "--out", str(target))
        assert got.returncode == 0, got.stderr
        assert art.load(target).task == "single-b"
        assert art.load(tmp_path / "art" / run_id / "single-b.json") == art.load(target)  # the file copy
        missing = cli("download", "9999", "--server", server, "--out", str(tmp_path / "x.json"))
        assert missing.returncode == 2 and "404" in missing.stderr
        # export: the run's tables through the api are the database's own, row for row
        through_api = cli("export", run_id, "--server", server, "--format", "json", "--out", str(tmp_path / "api"))
        assert through_api.returncode == 0, through_api.stderr
        assert "1 runs" in through_api.stdout and "2 heldout_episodes" in through_api.stdout
        from_file = cli("export", str(tmp_path / "cli.db"), "--format", "json", "--out", str(tmp_path / "db"))
        assert from_file.returncode == 0, from_file.stderr
        for table in ("runs", "generations", "champions", "heldout_episodes"):
            served = json.loads((tmp_path / "api" / f"{table}.json").read_text())
            stored = json.loads((tmp_path / "db" / f"{table}.json").read_text())
            assert served and served == [row for row in stored if row["run_id"] == run_id], table
        unknown = cli(
            "export", "00000000-0000-4000-8000-000000000000", "--server", server, "--out", str(tmp_path / "x")
        )
        assert unknown.returncode == 2 and "no run '00000000-0000-4000-8000-000000000000'" in unknown.stderr
    finally:
        procs.stop()
