"""A Ctrl-C stops a folder's run between two candidates, and the command returns only once it has stopped:
nothing is evaluated or written after, and the run stays RUNNING, its lease handed back, to be resumed."""

import signal
import threading
import time

import numpy as np
import pytest

from services.run.evaluators import LocalEvaluator
from services.run.experiment import ExperimentSpec
from services.run.folder_run import FolderRun
from storage.records import RUNNING


class SlowEvaluator(LocalEvaluator):
    """A candidate at a time, each taking long enough for the Ctrl-C to land in the middle of one."""

    def __init__(self, seconds: float) -> None:
        super().__init__()
        self.seconds, self.evaluated = seconds, 0

    def evaluate_batch(self, genomes, spec, seeds, stop=None):
        seeds = np.asarray(seeds)
        out = []
        for i in range(len(genomes)):
            if stop is not None:
                stop()
            time.sleep(self.seconds)
            out += super().evaluate_batch(genomes[i : i + 1], spec, seeds[i : i + 1] if seeds.ndim == 2 else seeds)
            self.evaluated += 1
        return out


def _ctrl_c_once(evaluator: SlowEvaluator, after: int, to_main: bool) -> list[float]:
    """A real SIGINT once ``after`` candidates are done, in the middle of the next one, taken by the main thread
    or by another (as the kernel may hand a terminal's Ctrl-C to any thread; Python then only marks it
    pending for the main thread); returns when it was sent."""
    sent: list[float] = []
    main = threading.main_thread().ident

    def send():
        while evaluator.evaluated < after:
            time.sleep(0.01)
        time.sleep(evaluator.seconds / 2)
        sent.append(time.monotonic())
        signal.pthread_kill(main if to_main else threading.get_ident(), signal.SIGINT)

    threading.Thread(target=send, daemon=True).start()
    return sent


@pytest.fixture
def ctrl_c_raises():
    """SIGINT raises KeyboardInterrupt, as from a terminal: a suite started in the background (as CI starts
    it) has SIGINT ignored."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)


@pytest.mark.parametrize("to_main", [True, False], ids=["taken by the main thread", "taken by another"])
def test_a_ctrl_c_returns_only_once_the_run_has_stopped_and_leaves_it_resumable(tmp_path, ctrl_c_raises, to_main):
    spec = ExperimentSpec.make("composite", "F2", "smoke", 5, {"generations": 3})
    folder = FolderRun.start(spec, tmp_path / "run")
    evaluator = SlowEvaluator(0.3)
    try:
        sent = _ctrl_c_once(evaluator, after=2, to_main=to_main)
        with pytest.raises(KeyboardInterrupt):
            folder.execute(evaluator)
        assert time.monotonic() - sent[0] < 5  # within a candidate and a poll, not at the run's end
        stopped_at = evaluator.evaluated
        names = {t.name for t in threading.enumerate()}
        time.sleep(3 * evaluator.seconds)
        assert evaluator.evaluated == stopped_at, "candidates were evaluated after the command returned"
        assert "folder-run" not in names and not any(n.startswith("stage") for n in names)
        assert folder.repo.get_run(folder.run.id).status == RUNNING
        taken = folder.repo.claim_run("the next evolve --resume", 60)  # its lease handed back: taken at once
        assert taken is not None and taken.id == folder.run.id
    finally:
        folder.close()
