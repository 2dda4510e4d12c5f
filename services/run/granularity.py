"""How a generation is cut into Ray tasks: whole candidates, chunks of them, or single episodes.

A generation is λ candidates × E episodes, all independent, and a barrier at its end (the ES needs every
fitness before the next ask). With W workers, tasks run in waves; the last wave may leave workers idle.
The paper's composite stages (λ = 100, E = 5) on 64 workers as one task per candidate are two waves with
28 of 64 workers idle in the second: an efficiency of at most 100/128 = 0.78. One task per episode is
500 tasks in 8 waves: at most 500/512 = 0.98. Short episodes go the other way: a task must be long
enough that dispatching it is cheap beside it, so small candidates are grouped.

``plan_tasks`` chooses, from λ, E, W and the cost of an episode, the cut with the best predicted
efficiency, and a finer cut for the last wave: the generation waits for its last task, so the last tasks
should be short (on 2 workers this halves the idle time at the barrier). The results do not depend on the
choice: an episode is computed the same in any task, and a candidate's fitness is the mean of its episodes
in episode order (``worker.evaluate.merge``).
``simulate`` replays a cut with random episode durations under list scheduling, the way Ray hands
queued tasks to free workers, for the efficiency tables of docs/speed.md (``swarmevo bench granularity``).
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass, replace

import numpy as np

from worker.names import Stage
from worker.seeding import generator

TASK_OVERHEAD_SECONDS = 0.005
"""Dispatch, argument transfer and result return of one task (measured on local Ray: a few ms)."""


@dataclass(frozen=True)
class TaskPlan:
    candidates_per_task: int
    episodes_per_task: int
    tasks: int
    predicted_efficiency: float
    """Busy worker-seconds over workers × wall seconds, for equal episode durations and the overhead, of the
    cut without its finer last wave."""
    tail_units: int = 0
    """How many of the last units are each cut into single candidates × ``tail_episodes`` (0: none)."""
    tail_episodes: int = 0

    def describe(self) -> str:
        cut = f"{self.candidates_per_task} candidate(s) × {self.episodes_per_task} episode(s)"
        if self.tail_units:
            cut += f", the last {self.tail_units} cut into 1 × {self.tail_episodes}"
        return cut


def task_units(plan: TaskPlan, n_candidates: int, episodes: int) -> list[tuple[int, int, int, int]]:
    """The tasks of a generation in the order they are queued: (first candidate, candidates, first episode,
    episodes) each; every candidate's episodes are covered once."""
    c, e = plan.candidates_per_task, plan.episodes_per_task
    units = [
        (s, min(c, n_candidates - s), f, min(e, episodes - f))
        for s in range(0, n_candidates, c)
        for f in range(0, episodes, e)
    ]
    if not plan.tail_units:
        return units
    head, last = units[: -plan.tail_units], units[-plan.tail_units :]
    t = plan.tail_episodes
    return head + [
        (s + i, 1, g, min(t, f + u - g)) for s, n, f, u in last for i in range(n) for g in range(f, f + u, t)
    ]


def _with_tail(
    plan: TaskPlan, n_candidates: int, episodes: int, workers: int, episode_seconds: float, min_task_seconds: float
) -> TaskPlan:
    """``plan`` with its last wave cut into single candidates and the fewest episodes that still last half a
    minimum task, when that is finer than the plan's own cut."""
    e = plan.episodes_per_task
    t = next((d for d in range(1, e + 1) if e % d == 0 and d * episode_seconds >= min_task_seconds / 2), e)
    if plan.candidates_per_task == 1 and t == e:
        return plan
    tailed = replace(plan, tail_units=min(workers, plan.tasks), tail_episodes=t)
    return replace(tailed, tasks=len(task_units(tailed, n_candidates, episodes)))


def _predict(k: int, episodes: int, workers: int, episode_seconds: float, c: int, e: int, overhead: float) -> TaskPlan:
    tasks = math.ceil(k / c) * math.ceil(episodes / e)
    waves = math.ceil(tasks / workers)
    work = k * episodes * episode_seconds
    wall = waves * (c * e * episode_seconds + overhead)
    return TaskPlan(c, e, tasks, work / (workers * wall))


def plan_tasks(
    n_candidates: int,
    episodes: int,
    workers: int,
    episode_seconds: float,
    min_task_seconds: float = 0.25,
    overhead: float = TASK_OVERHEAD_SECONDS,
) -> TaskPlan:
    """The cut with the best predicted efficiency; among equals, the one with the fewest tasks.

    Candidates whole (grouped so that a task lasts at least ``min_task_seconds``, but never more per task
    than the workers' share), or each candidate's episodes split into equal parts (a divisor of E).
    """
    if n_candidates < 1 or episodes < 1 or workers < 1:
        raise ValueError(f"need at least one candidate, episode and worker, got {n_candidates}, {episodes}, {workers}")
    per_candidate = episodes * episode_seconds
    group = max(1, min(math.ceil(min_task_seconds / max(per_candidate, 1e-12)), math.ceil(n_candidates / workers)))
    options = [_predict(n_candidates, episodes, workers, episode_seconds, group, episodes, overhead)]
    if group == 1:
        for e in range(1, episodes):
            if episodes % e == 0:
                options.append(_predict(n_candidates, episodes, workers, episode_seconds, 1, e, overhead))
    best = max(options, key=lambda p: (round(p.predicted_efficiency, 6), -p.tasks))
    return _with_tail(best, n_candidates, episodes, workers, episode_seconds, min_task_seconds)


def simulate(
    plan: TaskPlan,
    n_candidates: int,
    episodes: int,
    workers: int,
    durations: np.ndarray,
    overhead: float = TASK_OVERHEAD_SECONDS,
) -> float:
    """Efficiency of one generation under list scheduling: each free worker takes the next queued task.

    ``durations`` (λ × E seconds) are the episodes' own times; a task lasts the sum of its episodes plus
    the overhead; the generation ends when the last task does.
    """
    tasks = [
        float(durations[s : s + n, f : f + u].sum()) + overhead
        for s, n, f, u in task_units(plan, n_candidates, episodes)
    ]
    free = [0.0] * min(workers, len(tasks))
    heapq.heapify(free)
    end = 0.0
    for t in tasks:
        done = heapq.heappop(free) + t
        end = max(end, done)
        heapq.heappush(free, done)
    return float(durations.sum()) / (workers * end)


def measured_durations(episodes: int = 16, steps: int = 600, seed: int = 0) -> np.ndarray:
    """Wall seconds of ``episodes`` episodes of random exploration networks on fresh layouts, per step."""
    import time

    from worker.controllers.artefact import elman_artefact
    from worker.controllers.swarm import SingleController
    from worker.episode import run_episode
    from worker.seeding import generator
    from worker.sim.world import World

    world = World()
    rng = generator(seed, 7)
    out = []
    run_episode(world, SingleController(elman_artefact(Stage.EXPLORATION, rng.uniform(-1, 1, 232), 0.05), 30), 0, 20)
    for k in range(episodes):
        ctl = SingleController(elman_artefact(Stage.EXPLORATION, rng.uniform(-1, 1, 232), 0.05), 30)
        t0 = time.perf_counter()
        run_episode(world, ctl, 1000 + k, steps)
        out.append((time.perf_counter() - t0) / steps)
    return np.array(out)


def efficiency_table(
    per_step: np.ndarray,
    steps: int = 3000,
    episodes: int = 5,
    lams=(100, 400),
    workers=(64, 256),
    generations: int = 20,
    seed: int = 0,
) -> list[dict]:
    """Simulated efficiency of one task per candidate against the chosen cut, for each λ and W: episode
    durations drawn from the measured per-step times (their spread), over ``generations`` generations."""
    rng = generator(seed)
    rows = []
    for lam in lams:
        for w in workers:
            whole = TaskPlan(1, episodes, lam, 0.0)
            mean_episode = float(per_step.mean()) * steps
            chosen = plan_tasks(lam, episodes, w, mean_episode)
            sims = {"whole": [], "chosen": []}
            for _ in range(generations):
                d = rng.choice(per_step, size=(lam, episodes)) * steps
                sims["whole"].append(simulate(whole, lam, episodes, w, d))
                sims["chosen"].append(simulate(chosen, lam, episodes, w, d))
            rows.append(
                {
                    "lam": lam,
                    "episodes": episodes,
                    "workers": w,
                    "one_task_per_candidate": round(float(np.mean(sims["whole"])), 3),
                    "chosen": chosen.describe(),
                    "tasks": chosen.tasks,
                    "chosen_efficiency": round(float(np.mean(sims["chosen"])), 3),
                }
            )
    return rows
