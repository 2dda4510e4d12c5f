"""An error raised while a coordinator stops (a pool or Ray already shut down under it) leaves the run
RUNNING, to be resumed, where the same error in a run that is not stopping marks it FAILED."""

import numpy as np

from services.run.coordinator import Coordinator
from services.run.evaluators import LocalEvaluator
from services.run.experiment import ExperimentSpec
from services.run.submit import submit
from storage.records import FAILED, RUNNING
from tests.helpers import sqlite_repository


class ShutDownUnder(LocalEvaluator):
    """Fails its second batch as a pool shut down under it fails; with ``stop``, asks the coordinator to stop
    first, as a Ctrl-C or SIGTERM does."""

    def __init__(self, stop=None) -> None:
        super().__init__()
        self.stop, self.batches = stop, 0

    def evaluate_batch(self, genomes, spec, seeds, stop=None):
        self.batches += 1
        if self.batches == 2:
            if self.stop is not None:
                self.stop.set()
            raise RuntimeError("cannot schedule new futures after shutdown")
        return super().evaluate_batch(genomes, spec, np.asarray(seeds), stop)


def _execute(tmp_path, stopping: bool) -> str:
    repo = sqlite_repository(f"sqlite:///{tmp_path / 'c.db'}")
    run = submit(repo, ExperimentSpec.make("composite", "F2", "smoke", 3, {"generations": 2}), "r")
    coordinator = Coordinator(repo, LocalEvaluator(), lease_seconds=30)
    coordinator.evaluator = ShutDownUnder(coordinator.stop if stopping else None)
    coordinator.execute(repo.claim_run(coordinator.owner, 30))
    return repo.get_run(run.id).status


def test_an_error_while_stopping_leaves_the_run_resumable(tmp_path):
    assert _execute(tmp_path, stopping=True) == RUNNING


def test_the_same_error_in_a_run_not_stopping_fails_it(tmp_path):
    assert _execute(tmp_path, stopping=False) == FAILED
