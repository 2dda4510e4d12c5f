"""The coordinator's loop never dies: storage that is busy or full is waited out, any other error is
logged, named in its health, and the loop goes on."""

import threading
import time

from services.run.coordinator import Coordinator
from services.run.evaluators import LocalEvaluator
from services.run.patience import ServiceHealth, Stopping, patiently
from storage.memory import MemoryRepository
from storage.records import StorageUnavailable


def test_patiently_retries_a_busy_database_and_names_it_meanwhile():
    health, stop, calls, seen = ServiceHealth(), threading.Event(), [], []

    def flaky():
        calls.append(1)
        seen.append(health.problem())
        if len(calls) < 3:
            raise StorageUnavailable("the database is unavailable (database is locked)")
        return "done"

    assert patiently(flaky, health, "claim", stop) == "done"
    assert seen[0] is None and "database is locked" in seen[2] and "claim" in seen[2]
    assert health.problem() is None


def test_patiently_raises_other_errors_at_once_and_stops_with_the_coordinator():
    health, stop = ServiceHealth(), threading.Event()
    try:
        patiently(lambda: 1 / 0, health, "claim", stop)
    except ZeroDivisionError:
        pass
    else:
        raise AssertionError("a bug must not be retried")
    stop.set()
    t0 = time.monotonic()
    try:
        patiently(lambda: (_ for _ in ()).throw(OSError(28, "No space left on device")), health, "run", stop)
    except Stopping as exc:
        assert "disk is full" in str(exc)
    assert time.monotonic() - t0 < 1


def test_the_loop_survives_an_error_and_goes_on():
    repo = MemoryRepository()
    real = repo.claim_run
    failures = [RuntimeError("a bug in claim")]

    def claim(owner, lease):
        if failures:
            raise failures.pop()
        return real(owner, lease)

    repo.claim_run = claim
    coordinator = Coordinator(repo, LocalEvaluator(), poll_seconds=0.05)
    problems = []
    loop = threading.Thread(
        target=coordinator.serve, kwargs={"on_idle": lambda: problems.append(coordinator.health.problem())}, daemon=True
    )
    loop.start()
    deadline = time.monotonic() + 10
    while len(problems) < 2 and time.monotonic() < deadline:
        time.sleep(0.05)
    assert "a bug in claim" in problems[0]  # named while it lasted
    assert loop.is_alive() and problems[-1] is None  # logged, waited, went on, recovered
    coordinator.stop.set()
    loop.join(5)
    assert not loop.is_alive()


def test_a_wait_that_ends_in_another_error_leaves_no_problem_behind():
    health, stop, calls = ServiceHealth(), threading.Event(), []

    def busy_then_bug():
        calls.append(1)
        if len(calls) == 1:
            raise StorageUnavailable("the database is unavailable (database is locked)")
        raise KeyError("lease lost")

    try:
        patiently(busy_then_bug, health, "run x", stop)
    except KeyError:
        pass
    assert health.problem() is None
