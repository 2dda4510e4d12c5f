"""How a generation is cut into tasks (services/run/granularity.py): the paper's case, short episodes, and
the simulation docs/speed.md's efficiency table comes from."""

import numpy as np
import pytest

from services.run.granularity import TaskPlan, plan_tasks, simulate, task_units


def test_the_papers_composite_stage_on_64_workers_is_cut_into_episodes():
    whole = TaskPlan(1, 5, 100, 0.0)
    assert simulate(whole, 100, 5, 64, np.ones((100, 5)), overhead=0.0) == pytest.approx(100 / 128)
    plan = plan_tasks(100, 5, 64, episode_seconds=0.3)  # 3000 steps at ~100 µs
    assert (plan.candidates_per_task, plan.episodes_per_task, plan.tasks) == (1, 1, 500)
    assert simulate(plan, 100, 5, 64, np.ones((100, 5)), overhead=0.0) == pytest.approx(500 / 512)
    assert plan.predicted_efficiency > 0.95 > 100 / 128  # with 5 ms of dispatch per task


def test_many_candidates_stay_whole_and_short_ones_are_grouped():
    assert plan_tasks(128, 5, 64, episode_seconds=0.3).episodes_per_task == 5  # two full waves: no idle worker
    assert plan_tasks(400, 5, 64, episode_seconds=0.3).episodes_per_task == 1  # 7 waves of 64 would idle 48
    short = plan_tasks(120, 2, 2, episode_seconds=0.01)
    assert short.episodes_per_task == 2 and short.candidates_per_task > 1
    assert short.candidates_per_task <= 60  # never more than the workers' share


def test_simulation_equals_the_prediction_for_equal_durations_and_spreads_lower_it():
    plan = plan_tasks(100, 5, 256, episode_seconds=0.3)
    equal = simulate(plan, 100, 5, 256, np.full((100, 5), 0.3))
    assert equal == pytest.approx(plan.predicted_efficiency, rel=1e-9)
    spread = np.random.default_rng(0).lognormal(np.log(0.3), 0.3, (100, 5))
    assert simulate(plan, 100, 5, 256, spread) < equal


def test_bad_sizes_are_refused():
    with pytest.raises(ValueError, match="at least one"):
        plan_tasks(0, 5, 4, 0.1)


def test_the_efficiency_table_compares_the_chosen_cut_with_one_task_per_candidate():
    from services.run.granularity import efficiency_table

    rows = efficiency_table(np.full(4, 100e-6), generations=2)
    assert [(r["lam"], r["workers"]) for r in rows] == [(100, 64), (100, 256), (400, 64), (400, 256)]
    for r in rows:
        assert r["chosen_efficiency"] >= r["one_task_per_candidate"]
    assert rows[0]["one_task_per_candidate"] == pytest.approx(100 / 128, abs=0.01)


@pytest.mark.parametrize(
    "lam, episodes, workers, seconds",
    [(50, 2, 2, 0.72), (128, 5, 64, 0.3), (120, 2, 2, 0.01), (100, 5, 64, 0.3), (7, 3, 4, 1.0)],
)
def test_the_units_cover_every_episode_once_and_the_last_wave_is_finer(lam, episodes, workers, seconds):
    plan = plan_tasks(lam, episodes, workers, seconds)
    units = task_units(plan, lam, episodes)
    assert len(units) == plan.tasks
    covered = np.zeros((lam, episodes), int)
    for s, n, f, u in units:
        covered[s : s + n, f : f + u] += 1
    assert (covered == 1).all()
    bulk = plan.candidates_per_task * plan.episodes_per_task
    if plan.tail_units:
        assert all(n * u < bulk for _, n, _, u in units[-plan.tail_units :])
        assert plan.tail_episodes * seconds >= 0.125 or plan.tail_episodes == plan.episodes_per_task
    else:
        assert plan.candidates_per_task == 1 and plan.episodes_per_task == 1 or plan.tail_episodes == 0


def test_the_allocation_stage_on_two_workers_ends_on_single_episodes():
    plan = plan_tasks(50, 2, 2, episode_seconds=6000 * 120e-6)
    assert (plan.candidates_per_task, plan.episodes_per_task, plan.tail_units, plan.tail_episodes) == (1, 2, 2, 1)
    assert task_units(plan, 50, 2)[-4:] == [(48, 1, 0, 1), (48, 1, 1, 1), (49, 1, 0, 1), (49, 1, 1, 1)]
    assert plan.describe() == "1 candidate(s) × 2 episode(s), the last 2 cut into 1 × 1"
    # with the spread of real episodes, the other worker idles for less at the end, on average
    rng = np.random.default_rng(1)
    draws = [rng.lognormal(np.log(0.3), 0.3, (50, 2)) for _ in range(200)]
    flat = TaskPlan(1, 2, 50, 0.0)
    assert np.mean([simulate(plan, 50, 2, 2, d) for d in draws]) > np.mean([simulate(flat, 50, 2, 2, d) for d in draws])
