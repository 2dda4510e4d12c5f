"""A comparison's wall time counts the time its runs spent evolving, not the stops between invocations."""

from datetime import datetime, timedelta
from types import SimpleNamespace

import pytest

from services.experiments.paper_comparison.run import _run_seconds

T0 = datetime(2026, 12, 22, 18, 0, 0)


def _gen(stage: str, ends_after_s: float, seconds: float):
    return SimpleNamespace(stage=stage, committed_at=T0 + timedelta(seconds=ends_after_s), metrics={"seconds": seconds})


class _Repo:
    """The one read _run_seconds makes of a store: each run's generations."""

    def __init__(self, runs: dict[str, list]):
        self.runs = runs

    def generation_metrics(self, run_id: str, limit: int):
        return self.runs[run_id]


def test_a_stop_between_invocations_is_not_counted_and_overlapping_stages_count_once():
    stopped = [_gen("exploration", 100, 100), _gen("exploration", 200, 100)]
    stopped += [_gen("exploration", 2 * 86_400 + 100, 100)]  # resumed two days later
    side_by_side = [_gen("exploration", 50, 50), _gen("decomposition", 150, 100), _gen("transportation", 140, 80)]
    side_by_side += [_gen("allocation", 200, 40)]  # a gap of 10 s between the stages (held-out): not counted
    repo = _Repo({"a": stopped, "b": side_by_side, "c": []})
    assert _run_seconds(repo, ["a"]) == pytest.approx(300)
    assert _run_seconds(repo, ["b"]) == pytest.approx(50 + 100 + 40)
    assert _run_seconds(repo, ["a", "b", "c"]) == pytest.approx(490)
