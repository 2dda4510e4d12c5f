"""The portable controller (numpy only) against swarmevo's own controllers, on observations recorded in real
episodes: the same subtask choices and gripper, and wheel speeds within 1e-12 (in fact bit for bit)."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from worker.controllers.artefact import composite_artefact, elman_artefact
from worker.controllers.swarm import controller_from_artefact
from worker.controllers.tasks import TASKS
from worker.names import Stage
from worker.portable_controller import Controller
from worker.seeding import generator
from worker.sim.world import World

PORTABLE = Path(__file__).resolve().parents[2] / "worker" / "portable_controller.py"


def _random(task, rng, hidden=None):
    spec = TASKS[task]
    h = hidden or spec.hidden
    n = h * len(spec.inputs) + h * h + h + spec.outputs * h + spec.outputs
    return elman_artefact(task, rng.uniform(-1, 1, n), 0.05, hidden=h)


def _composite(rng):
    leaves = [_random(t, rng) for t in (Stage.EXPLORATION, Stage.DECOMPOSITION, Stage.TRANSPORTATION)]
    n = 10 * 6 + 10 * 10 + 10 + 3 * 10 + 3
    return composite_artefact(rng.uniform(-1, 1, n), 0.05, leaves)


@pytest.mark.parametrize("kind", ["composite", "single-a", "single-b", "exploration"])
def test_the_portable_controller_matches_swarmevo_on_recorded_observations(kind):
    rng = generator(41, 7)
    artefact = _composite(rng) if kind == "composite" else _random(kind, rng)
    world = World()
    n = world.config.n_robots
    ours = controller_from_artefact(artefact, n)
    theirs = Controller(artefact.to_json(), n)
    obs = world.reset(5)
    ours.reset()
    theirs.reset()
    switches = 0
    last = None
    for _ in range(600):
        wheels, gripper, subtask = ours.act(obs)
        p_wheels, p_gripper, p_subtask = theirs.act(obs)
        assert np.array_equal(subtask, p_subtask) and np.array_equal(gripper, p_gripper)
        assert np.max(np.abs(wheels - p_wheels)) <= 1e-12
        assert np.array_equal(wheels, p_wheels)  # the same operations in the same order: the same bits
        if last is not None:
            switches += int(np.sum(subtask != last))
        last = subtask.copy()
        obs = world.step(wheels, gripper, subtask)
    if kind == "composite":
        assert switches > 0 and len(set(last.tolist())) >= 1  # the arbitrator really allocated


def test_the_portable_module_runs_without_swarmevo(tmp_path):
    """Copied alone into an empty folder and run by a Python that cannot import swarmevo's packages."""
    rng = generator(3, 1)
    (tmp_path / "portable_controller.py").write_text(PORTABLE.read_text())
    (tmp_path / "champion.json").write_text(_composite(rng).to_json())
    script = (
        "import json, sys, numpy as np\n"
        "sys.path.insert(0, '.')\n"
        "for name in ('worker', 'services', 'storage', 'api', 'numba', 'pymunk'):\n"
        "    sys.modules[name] = None  # importing any of them now fails\n"
        "from portable_controller import Controller\n"
        "ctl = Controller(json.load(open('champion.json')), 30)\n"
        "w, g, s = ctl.act(np.zeros((30, 20)))\n"
        "print(w.shape, g.dtype, sorted(set(s.tolist())))\n"
    )
    out = subprocess.run([sys.executable, "-I", "-c", script], cwd=tmp_path, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith("(30, 2) bool")


def test_a_v1_artefact_is_refused():
    doc = _random(Stage.SINGLE_A, generator(1, 1)).to_dict()
    del doc["sensors"]
    with pytest.raises(ValueError, match="SPEC v1"):
        Controller(doc, 30)
