"""A cancel takes effect within seconds, even in the middle of a long generation, and releases the workers."""

import threading
import time

import pytest

from services.run.coordinator import Coordinator
from services.run.evaluators import LocalEvaluator, RayEvaluator
from services.run.experiment import ExperimentSpec
from services.run.submit import submit
from storage.records import CANCELLED, RUNNING
from tests.helpers import sqlite_repository

# One generation of exploration is 4 candidates × 1 episode × 100,000 steps: minutes, where the cancel
# must land in seconds.
LONG = {"generations": 2, "lam": 4, "mu": 2, "episodes": 1, "steps_subtask": 100_000, "heldout": 1}


def _repo(tmp_path):
    url = f"sqlite:///{tmp_path / 'c.db'}"
    return sqlite_repository(url)


def _cancel_mid_generation(repo, evaluator) -> float:
    run = submit(repo, ExperimentSpec.make("composite", "F2", "smoke", 4, LONG), "long")
    coordinator = Coordinator(repo, evaluator, lease_seconds=30)
    thread = threading.Thread(target=coordinator.serve, kwargs={"exit_when_idle": True}, daemon=True)
    thread.start()
    deadline = time.monotonic() + 60
    while repo.get_run(run.id).status != RUNNING and time.monotonic() < deadline:
        time.sleep(0.1)
    time.sleep(3.0)  # well inside the first generation
    assert repo.get_run(run.id).generations_done == 0
    repo.request_cancel(run.id)
    t0 = time.monotonic()
    while repo.get_run(run.id).status != CANCELLED and time.monotonic() - t0 < 60:
        time.sleep(0.1)
    took = time.monotonic() - t0
    assert repo.get_run(run.id).status == CANCELLED
    coordinator.stop.set()
    thread.join(30)
    return took


def test_a_cancel_lands_between_candidates_in_process(tmp_path):
    # a candidate of 100,000 steps takes several seconds here; the cancel waits for at most one
    assert _cancel_mid_generation(_repo(tmp_path), LocalEvaluator()) < 20  # the generation takes 30+


@pytest.mark.ray
def test_a_cancel_stops_the_ray_tasks_within_seconds_and_frees_the_workers(tmp_path, local_ray):
    ray = local_ray(2)
    evaluator = RayEvaluator(2)
    assert _cancel_mid_generation(_repo(tmp_path), evaluator) < 5
    # the workers are free again: a short task gets a CPU at once
    deadline = time.monotonic() + 20
    while ray.available_resources().get("CPU", 0) < 2 and time.monotonic() < deadline:
        time.sleep(0.2)
    assert ray.available_resources().get("CPU", 0) == 2
