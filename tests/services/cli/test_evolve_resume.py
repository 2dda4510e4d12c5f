"""``swarmevo evolve --resume``: a run interrupted as a user interrupts it (Ctrl-C in a real subprocess) goes
on from its folder's database, on another number of workers, and ends where an uninterrupted run of the same
settings ends."""

import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from contextlib import closing
from pathlib import Path

import pytest

from services.cli import main
from tests.helpers import ROOT, swarmevo
from worker.controllers import artefact as art

SETTINGS = [
    "--experiment",
    "composite",
    "--fitness",
    "F2",
    "--preset",
    "smoke",
    "--seed",
    "11",
    "--workers",
    "1",
    "--set",
    "generations=8",
]
TIMING = {"seconds", "evals_per_second"}


def _committed(db: Path) -> int:
    if not db.exists():
        return 0
    try:
        with closing(sqlite3.connect(f"file:{db}?mode=ro", uri=True, timeout=1)) as c:  # closed: a reader left
            return c.execute("SELECT count(*) FROM generations").fetchone()[0]  # open keeps the WAL file there
    except sqlite3.OperationalError:  # not created yet
        return 0


def _without_run_id(doc):
    if isinstance(doc, dict):
        return {k: _without_run_id(v) for k, v in doc.items() if k != "run_id"}
    return [_without_run_id(v) for v in doc] if isinstance(doc, list) else doc


def _champions(out: Path) -> dict:
    """Each champion whole (genes, σ, its leaves, held-out record), but for the id of the run that made it."""
    found = {}
    for path in sorted((out / "champions").glob("*.json")):
        art.load(path)  # a valid artefact
        found[path.stem] = _without_run_id(json.loads(path.read_text()))
    return found


def _history(out: Path) -> list[dict]:
    rows = [json.loads(line) for line in (out / "history.jsonl").read_text().splitlines()]
    return sorted(({k: v for k, v in r.items() if k not in TIMING} for r in rows), key=lambda r: json.dumps(r))


@pytest.mark.slow
@pytest.mark.ray
def test_an_interrupted_evolve_resumes_to_the_uninterrupted_result(tmp_path, capsys):
    whole = tmp_path / "whole"
    assert main(["evolve", *SETTINGS, "--out", str(whole)]) == 0

    cut = tmp_path / "cut"
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen(
        [sys.executable, "-m", "api.cli", "evolve", *SETTINGS, "--out", str(cut)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        cwd=ROOT,
        start_new_session=True,
        # as from a terminal: a suite started in the background (CI) has SIGINT ignored, and that is inherited
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    try:
        deadline = time.monotonic() + 240
        while _committed(cut / "run.db") < 3 and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.005)
        # frozen first, so that a fast machine cannot finish the run before the Ctrl-C lands (a generation
        # of this run takes some 30 ms once numba's kernels are cached)
        os.killpg(proc.pid, signal.SIGSTOP)
        assert proc.poll() is None, "the run ended before it could be interrupted"
        os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C, handled as the process thaws
        os.killpg(proc.pid, signal.SIGCONT)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130, err
    assert "--resume` goes on from the last committed generation" in err
    done = _committed(cut / "run.db")
    assert 3 <= done < 4 * 8, done  # cut in the middle: some generations committed, not all
    assert not (cut / "summary.json").exists()

    capsys.readouterr()
    again = ["evolve", *SETTINGS, "--out", str(cut)]
    assert main(again) == 2  # a folder holding a run is never started over by accident
    assert "give --resume to go on with it" in capsys.readouterr().err
    other = [a if a != "11" else "12" for a in again]
    assert main([*other, "--resume"]) == 2
    assert "holds a run of" in capsys.readouterr().err and _committed(cut / "run.db") == done

    # its own settings, on a local Ray of two workers this time: the result does not depend on their number
    resumed = swarmevo("evolve", "--out", str(cut), "--resume", "--workers", "2")
    assert resumed.returncode == 0, resumed.stderr
    assert f"resuming after {done} committed generations" in resumed.stderr
    assert _champions(cut) == _champions(whole)
    assert _history(cut) == _history(whole)
    summary = json.loads((cut / "summary.json").read_text())
    assert summary["resumed_after_generations"] == done
    assert not (cut / "run.db-wal").exists()  # closed: the folder's database is one file

    # a finished run resumed again: nothing is evolved, its files are written again
    (cut / "champions" / "allocation.json").unlink()
    assert main(["evolve", "--out", str(cut), "--resume", "--workers", "1"]) == 0
    assert _champions(cut) == _champions(whole)


def test_resume_needs_a_run_and_excludes_force(tmp_path, capsys):
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main(["evolve", "--out", str(empty), "--resume"]) == 2
    assert "holds no run to resume (no run.db)" in capsys.readouterr().err
    with pytest.raises(SystemExit) as both:
        main(["evolve", *SETTINGS, "--out", str(empty), "--resume", "--force"])
    assert both.value.code == 2
    assert "not allowed with argument" in capsys.readouterr().err


def test_a_failing_file_write_leaves_the_run_resumable(tmp_path, monkeypatch, capsys):
    """A full disk or a closed pipe while writing the folder's files stops the run; it is not marked FAILED."""
    import services.run.evolve as evolve

    out = tmp_path / "run"
    real = evolve.save_artefact
    calls = []

    def disk_full(champion, path):
        calls.append(path)
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(evolve, "save_artefact", disk_full)
    assert main(["evolve", *SETTINGS, "--set", "generations=2", "--out", str(out)]) == 2
    assert "No space left on device" in capsys.readouterr().err and calls
    monkeypatch.setattr(evolve, "save_artefact", real)
    assert main(["evolve", "--out", str(out), "--resume", "--workers", "1"]) == 0
    assert {p.stem for p in (out / "champions").glob("*.json")} == {
        "exploration",
        "decomposition",
        "transportation",
        "allocation",
    }
