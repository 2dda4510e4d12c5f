"""The CLI as a user runs it: a real subprocess of the installed console script."""

import json
import os
import statistics
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from services.run.references import shipped_files
from storage.engine import make_engine
from storage.repository import SqlRepository
from tests.helpers import swarmevo
from worker.controllers import artefact as art

ROOT = Path(__file__).resolve().parents[3]


def test_simulate_scripted_prints_the_metrics_as_json():
    out = swarmevo("simulate", "--scripted", "--seed", "4", "--steps", "1500", "--json")
    assert out.returncode == 0, out.stderr
    metrics = json.loads(out.stdout)
    assert metrics["steps"] == 1500
    assert metrics["resources_collected"] > 0
    assert set(metrics) >= {
        "packages_unpacked",
        "coverage",
        "collisions",
        "sum_d_ir",
        "sum_d_rp",
        "r_decomposition",
        "r_transportation",
        "steps_exploration",
    }
    assert metrics["seed"] == 4 and metrics["controller"] == "scripted"
    f = metrics["fitness"]  # each of the paper's fitness functions of this episode (worker/fitness.py)
    assert set(f) == {"F_ex", "F_de", "F_tr", "F1", "F2"}
    assert f["F1"] == metrics["sum_d_ir"]
    assert f["F2"] == metrics["sum_d_ir"] + 0.1 * metrics["coverage"] + 0.1 * metrics["sum_d_rp"]
    assert f["F_ex"] == metrics["coverage"] - (1 / 30) * metrics["collisions"]  # w = 1/N of the paper's 30


def test_simulate_runs_an_artefact(tmp_path):
    genome = np.random.default_rng(0).uniform(-1, 1, 883)
    path = tmp_path / "b.json"
    art.save(art.elman_artefact("single-b", genome, 0.05), path)
    out = swarmevo("simulate", "--controller", str(path), "--seed", "1", "--steps", "200", "--json")
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["steps"] == 200


@pytest.mark.parametrize(
    "content, needle",
    [
        ("not json", "JSON"),
        ('{"format": "swarmevo.controller/1", "sensors": 2, "kind": "elman", "task": "flying"}', "task"),
        # an artefact of SPEC v1 (no sensors field) is refused, with the reason, not reinterpreted
        ('{"format": "swarmevo.controller/1", "kind": "elman", "task": "exploration"}', "SPEC v1"),
        ('{"format": "other"}', "format"),
    ],
)
def test_malformed_controller_file_gives_one_line_and_exit_2(tmp_path, content, needle):
    path = tmp_path / "bad.json"
    path.write_text(content)
    out = swarmevo("simulate", "--controller", str(path), "--seed", "1")
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], out.stderr


def test_missing_controller_file_and_bad_flags_exit_2(tmp_path):
    out = swarmevo("simulate", "--controller", str(tmp_path / "none.json"), "--seed", "1")
    assert out.returncode == 2 and "cannot read" in out.stderr
    assert swarmevo("simulate", "--scripted", "--seed", "-3").returncode == 2
    assert swarmevo("simulate", "--scripted").returncode == 2


def test_replay_writes_a_png_and_a_gif(tmp_path):
    png, gif = tmp_path / "r.png", tmp_path / "r.gif"
    out = swarmevo("replay", "--scripted", "--seed", "2", "--steps", "600", "--out", str(png))
    assert out.returncode == 0, out.stderr
    img = Image.open(png).convert("RGB")
    colours = {c for _, c in img.getcolors(1 << 20)}
    assert (40, 90, 220) in colours  # exploring robots are drawn blue
    out = swarmevo("replay", "--scripted", "--seed", "2", "--steps", "300", "--every", "50", "--out", str(gif))
    assert out.returncode == 0, out.stderr
    assert Image.open(gif).n_frames == 7
    assert swarmevo("replay", "--scripted", "--seed", "2", "--out", str(tmp_path / "x.bmp")).returncode == 2


def test_bench_sim_reports_medians_and_the_ratio():
    out = swarmevo("bench", "sim", "--json", "--repetitions", "2", "--steps", "200")
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout)
    assert report["repetitions"] == 2 and len(report["us_per_step_runs"]) == 2
    assert report["us_per_step_median"] > report["us_space_step_median"] > 0
    # the median of each repetition's ratio: its two runs took turns, slice by slice
    ratios = [f / b for f, b in zip(report["us_per_step_runs"], report["us_space_step_runs"])]
    assert report["ratio"] == pytest.approx(statistics.median(ratios), rel=1e-2)
    parts = report["us_parts_median"]
    assert set(parts) == {"controller", "sensors_and_accounting", "drive_and_gripper", "body_io", "physics"}
    assert parts["physics"] == report["us_space_step_median"] and all(v > 0 for v in parts.values())
    # the parts are parts of the step: together no more than an instrumented step can take
    assert sum(parts.values()) < 3 * report["us_per_step_median"]


def test_bench_sim_runs_other_swarm_sizes():
    out = swarmevo("bench", "sim", "--json", "--repetitions", "1", "--steps", "50", "--robots", "60")
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["robots"] == 60
    assert swarmevo("bench", "sim", "--robots", "0").returncode == 2


def test_bench_sim_scales_the_arena_with_the_swarm():
    out = swarmevo(
        "bench", "sim", "--json", "--repetitions", "1", "--steps", "30", "--robots", "90", "--arena", "scaled"
    )
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["arena"] == "scaled: 60 × 120 m, 30 resources, 15 packages"
    bad = swarmevo("bench", "sim", "--arena", "wide")
    assert bad.returncode == 2 and "--arena" in bad.stderr


def test_bench_scaling_interleaves_the_sizes_and_reports_their_growth():
    out = swarmevo("bench", "scaling", "--json", "--robots", "10", "40", "--rounds", "3", "--steps", "60")
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout)
    small, large = report["sizes"]
    assert (small["robots"], large["robots"], report["rounds"], report["arena"]) == (10, 40, 3, "scaled")
    assert small["growth_median"] == 1.0 and small["growth_rounds"] == [1.0] * 3
    assert len(large["growth_rounds"]) == 3 and large["growth_median"] > 1.0
    assert large["us_per_step_median"] >= large["us_per_step_min"] > small["us_per_step_min"] > 0
    assert large["space_step_growth_median"] == large["parts_growth_median"]["physics"] > 1.0
    # the small swarm runs four episodes a round, so that both sizes meet the same stretch of the host
    assert (small["episodes_per_round"], large["episodes_per_round"]) == (4, 1)
    assert set(large["us_parts_median"]) == set(large["parts_growth_median"]) >= {"controller", "physics"}
    assert all(us > 0 for us in large["us_parts_median"].values())
    same = swarmevo("bench", "scaling", "--robots", "30", "30")
    assert same.returncode == 2 and "two different swarm sizes" in same.stderr
    assert swarmevo("bench", "scaling", "--robots", "30").returncode == 2


@pytest.mark.parametrize(
    "make, needle",
    [
        (lambda p: p.write_text("[" * 5000 + "]" * 5000), "nested too deeply"),
        (
            lambda p: p.write_text(
                '{"format": "swarmevo.controller/1", "sensors": 2, "kind": "elman", "task": "exploration", '
                '"inputs": [], "hidden": 10, "outputs": 2, "genome": [1' + "0" * 400 + '], "sigma": 0.05}'
            ),
            "inputs",
        ),
        (
            lambda p: p.write_text('{"format": "swarmevo.controller/1", "sensors": 2, "kind": "elman", "task": ["x"]}'),
            "task",
        ),
        (lambda p: os.mkfifo(p), "not a regular file"),
        (lambda p: p.mkdir(), "not a regular file"),
    ],
)
def test_hostile_controller_files_give_one_line_and_exit_2(tmp_path, make, needle):
    path = tmp_path / "bad.json"
    make(path)
    out = swarmevo("simulate", "--controller", str(path), "--seed", "1")
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], out.stderr


def test_device_files_and_huge_integers_are_refused(tmp_path):
    out = swarmevo("simulate", "--controller", "/dev/zero", "--seed", "1")
    assert out.returncode == 2 and "not a regular file" in out.stderr
    from worker.controllers import artefact as art
    from worker.errors import ArtefactError

    spec_genes = 232
    doc = (
        '{"format": "swarmevo.controller/1", "sensors": 2, "kind": "elman", "task": "exploration", "inputs": '
        '["ir0","ir1","ir2","ir3","ir4","ir5","ir6","ir7","robot_dist","robot_bearing"], "hidden": 10, '
        '"outputs": 2, "genome": [' + ",".join(["0.1"] * (spec_genes - 1) + ["1" + "0" * 400]) + '], "sigma": 0.05}'
    )
    with pytest.raises(ArtefactError, match="too large"):
        art.loads(doc)


@pytest.mark.parametrize(
    "args, needle",
    [
        (("replay", "--scripted", "--seed", "1", "--out", "/nonexistent/dir/x.png"), "does not exist"),
        (("status", "abc", "--server", "notaurl"), "--server"),
        (("status", "abc", "--server", "http://[::1"), "not a URL"),
        (
            ("db", "upgrade", "--database-url", "sqlite:////proc/swarmevo.db"),
            "cannot upgrade sqlite:////proc/swarmevo.db",
        ),
        (("simulate", "--scripted", "--seed", "1", "--steps", "99999999999"), "at most 1000000"),
    ],
)
def test_bad_cli_input_is_an_error_line_and_exit_2_never_a_traceback(args, needle):
    out = swarmevo(*args)
    assert out.returncode == 2 and "Traceback" not in out.stderr, out.stderr
    assert needle in out.stderr.strip().splitlines()[-1], out.stderr


def test_replay_writes_an_mp4_that_decodes_with_one_frame_per_record(tmp_path):
    import imageio.v3 as iio

    out = tmp_path / "run.mp4"
    r = swarmevo("replay", "--scripted", "--seed", "2", "--steps", "300", "--every", "10", "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert "31 frames" in r.stdout
    frames = iio.imread(out, index=None, plugin="FFMPEG")
    assert frames.shape[0] == 31 and frames.shape[1:] == (338, 480, 3)
    # the robots are drawn in the subtask colours: the scripted policy explores (blue) at the start
    first = frames[0].reshape(-1, 3).astype(int)
    assert np.any((np.abs(first - (40, 90, 220)) < 40).all(axis=1))


def test_champions_import_takes_the_shipped_champions_once_and_refuses_bad_files(tmp_path):
    db = f"sqlite:///{tmp_path / 'c.db'}"
    first = swarmevo("champions", "import", "--shipped", "--database-url", db)
    assert first.returncode == 0, first.stderr
    assert first.stdout.count(": champion ") == len(shipped_files()) >= 3 and "already there" not in first.stdout
    shipped = ROOT / "docs" / "results" / "small" / "champions" / "composite-F2.json"
    again = swarmevo("champions", "import", str(shipped), "--database-url", db)
    assert again.returncode == 0 and "(composite F2" in again.stdout and "already there" in again.stdout
    runs = SqlRepository(make_engine(db)).list_runs()[0]
    index = json.loads((shipped.parent / "index.json").read_text())
    for run in runs:  # each reference records the overrides its arm ran under, from the artefact itself
        arm = f"{run.spec['experiment']}-{run.spec['fitness']}"
        assert run.spec["reference"]["overrides"] == index[arm]["overrides"] == run.spec["overrides"]
    bad = tmp_path / "bad.json"
    bad.write_text("{")
    out = swarmevo("champions", "import", str(shipped), str(bad), "--database-url", db)
    assert out.returncode == 2 and str(bad) in out.stderr and len(out.stderr.strip().splitlines()) == 1
    leaf = tmp_path / "leaf.json"
    art.save(art.elman_artefact("exploration", np.zeros(_genes("exploration")), 0.05), leaf)
    out = swarmevo("champions", "import", str(leaf), "--database-url", db)
    assert out.returncode == 2 and "part of a composite controller" in out.stderr
    assert swarmevo("champions", "import", "--database-url", db).returncode == 2


def _genes(task: str) -> int:
    from worker.controllers.elman import ElmanShape
    from worker.controllers.tasks import TASKS

    spec = TASKS[task]
    return ElmanShape(len(spec.inputs), spec.hidden, spec.outputs).n_genes


def test_evolve_and_replay_refuse_to_overwrite_a_result_unless_forced(tmp_path, capsys):
    from services.cli import main

    out = tmp_path / "run"
    args = [
        "evolve",
        "--experiment",
        "single-a",
        "--fitness",
        "F2",
        "--preset",
        "smoke",
        "--seed",
        "1",
        "--out",
        str(out),
        "--workers",
        "1",
        "--set",
        "generations=1",
        "--set",
        "lam=2",
    ]
    assert main(args) == 0
    before = (out / "summary.json").read_text()
    capsys.readouterr()
    assert main(args) == 2
    assert f"--out: {out} already holds a run" in capsys.readouterr().err
    assert (out / "summary.json").read_text() == before  # nothing touched
    (out / "subtasks.png").write_bytes(b"an older run's")  # a single-a run writes none: --force removes it
    assert main([*args, "--force"]) == 0
    assert not (out / "subtasks.png").exists()
    picture = tmp_path / "r.png"
    picture.write_bytes(b"mine")
    replay = ["replay", "--scripted", "--seed", "1", "--steps", "30", "--every", "10", "--out", str(picture)]
    capsys.readouterr()
    assert main(replay) == 2
    assert "exists; give --force" in capsys.readouterr().err and picture.read_bytes() == b"mine"
    assert main([*replay, "--force"]) == 0 and picture.read_bytes()[:4] == b"\x89PNG"
