"""A comparison's wall time counts the time its runs spent evolving: not the stops between invocations, not
the overlap of the stages that run side by side twice, and not a stage taken from the stage cache."""

from datetime import datetime, timedelta
from types import SimpleNamespace

import pytest

from services.experiments.paper_comparison.run import _run_seconds

T0 = datetime(2026, 12, 22, 18, 0, 0)


def _gen(stage: str, ends_after_s: float, seconds: float):
    return SimpleNamespace(stage=stage, committed_at=T0 + timedelta(seconds=ends_after_s), metrics={"seconds": seconds})


class _Repo:
    """The reads _run_seconds makes of a store: each run's generations, in commit order, and its cached stages."""

    def __init__(self, runs: dict[str, list], cached: dict[str, dict] | None = None):
        self.runs, self.cached = runs, cached or {}

    def generation_metrics(self, run_id: str, limit: int):
        return sorted(self.runs[run_id], key=lambda g: g.committed_at)

    def stage_sources(self, run_id: str) -> dict:
        return self.cached.get(run_id, {})


def test_a_stop_between_invocations_is_not_counted_and_overlapping_stages_count_once():
    stopped = [_gen("exploration", 100, 100), _gen("exploration", 200, 100)]
    stopped += [_gen("exploration", 2 * 86_400 + 100, 100)]  # resumed two days later
    # side by side: transportation [60, 140] lies inside decomposition [50, 150], and commits first; the
    # next decomposition generation [145, 155] begins inside the first one's interval
    side_by_side = [_gen("exploration", 50, 50), _gen("transportation", 140, 80), _gen("decomposition", 150, 100)]
    side_by_side += [_gen("decomposition", 155, 10), _gen("allocation", 200, 40)]  # a gap 155-160: not counted
    repo = _Repo({"a": stopped, "b": side_by_side, "c": []})
    assert _run_seconds(repo, ["a"]) == pytest.approx(300)
    assert _run_seconds(repo, ["b"]) == pytest.approx(50 + 105 + 40)
    assert _run_seconds(repo, ["a", "b", "c"]) == pytest.approx(495)


def test_a_stage_from_the_cache_is_counted_in_the_run_that_evolved_it_only():
    # adopted generations are copies committed together when adopted, each with its source's seconds
    adopted = [_gen(stage, 30, 25) for stage in ("exploration", "decomposition", "transportation") for _ in range(3)]
    repo = _Repo(
        {"f2": [*adopted, _gen("allocation", 90, 60)]},
        cached={"f2": dict.fromkeys(("exploration", "decomposition", "transportation"), "f1-run")},
    )
    assert _run_seconds(repo, ["f2"]) == pytest.approx(60)
