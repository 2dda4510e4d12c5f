"""The foraging world as a PettingZoo ``ParallelEnv`` (``pip install swarmevo[env]``), for multi-agent learners.

Agents ``robot_0`` … ``robot_{N−1}``. Each observes its row of SPEC §2's observation matrix (a Box of 20
values in [−1, 1], named by ``OBSERVATION_NAMES``) and acts with (left, right, gripper): wheel speeds in
[−5, 5] m/s, the gripper on above 0. Each robot's reward is its own part of ΣD_ir (SPEC §5): how much nearer
to the nest the resource it holds came during the step (all of it when the resource reaches the nest), so the
rewards of an episode sum to the part of ΣD_ir earned by carrying. Every agent is truncated at M steps; no
agent terminates earlier. The episode is the same world, physics and sensors as evolution's, so a policy
learned here is measured on the same terms.

    env = ForagingEnv()
    observations, infos = env.reset(seed=3, options={"n_robots": 30, "steps": 6000})
    while env.agents:
        actions = {a: policy(observations[a]) for a in env.agents}
        observations, rewards, terminations, truncations, infos = env.step(actions)
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from worker.seeding import generator
from worker.sim.config import WorldConfig
from worker.sim.observation import OBSERVATION_NAMES
from worker.sim.world import World

DEFAULT_STEPS = 6000  # the paper's M for the full task
MAX_WHEEL = 5.0
_IDLE = np.zeros(3)


class ForagingEnv(ParallelEnv):
    metadata = {"name": "swarmevo_foraging_v0", "render_modes": []}

    def __init__(self, n_robots: int = 30, steps: int = DEFAULT_STEPS) -> None:
        self._configure(n_robots, steps)
        self._obs_space = spaces.Box(-1.0, 1.0, (len(OBSERVATION_NAMES),), np.float64)
        self._act_space = spaces.Box(
            np.array([-MAX_WHEEL, -MAX_WHEEL, -1.0]), np.array([MAX_WHEEL, MAX_WHEEL, 1.0]), dtype=np.float64
        )
        self.agents: list[str] = []

    def _configure(self, n_robots: int, steps: int) -> None:
        if int(n_robots) < 1 or int(steps) < 1:
            raise ValueError(f"n_robots and steps must be at least 1, got {n_robots} and {steps}")
        self.world = World(WorldConfig(n_robots=int(n_robots)))
        self.steps = int(steps)
        self.possible_agents = [f"robot_{i}" for i in range(int(n_robots))]
        self._subtask = np.full(int(n_robots), -1, dtype=np.int64)  # no subtask: nothing is counted per subtask
        self._rewards = np.zeros(int(n_robots))  # World.step_actions writes each robot's reward here
        # Each step returns fresh dicts, copied from these (a copy costs a seventh of dict.fromkeys).
        self._false = dict.fromkeys(self.possible_agents, False)
        self._true = dict.fromkeys(self.possible_agents, True)

    def observation_space(self, agent: str) -> spaces.Box:
        return self._obs_space

    def action_space(self, agent: str) -> spaces.Box:
        return self._act_space

    def reset(self, seed: int | None = None, options: dict | None = None):
        """``seed`` (or ``options["layout_seed"]``) picks the layout; ``options["n_robots"]`` and
        ``options["steps"]`` (M) change the swarm and the episode length from then on."""
        options = dict(options or {})
        if "n_robots" in options or "steps" in options:
            self._configure(options.get("n_robots", len(self.possible_agents)), options.get("steps", self.steps))
        layout_seed = int(options.get("layout_seed", seed if seed is not None else 0))
        obs = self.world.reset(layout_seed)
        self.agents = list(self.possible_agents)
        self._t = 0
        self._infos = {a: {} for a in self.agents}
        return self._per_agent(obs), {a: {} for a in self.agents}

    def step(self, actions: dict):
        try:  # one array for the swarm in one pass: per-agent assignments cost more than the physics' margin
            a = np.array([actions[agent] for agent in self.possible_agents], dtype=np.float64)
        except KeyError:  # an agent without an action stands still with its gripper off
            a = np.array([actions.get(agent, _IDLE) for agent in self.possible_agents], dtype=np.float64)
        if a.shape != (len(self.possible_agents), 3):
            raise ValueError(f"each action is (left, right, gripper); got actions of shape {a.shape[1:]}")
        obs = self.world.step_actions(a, self._subtask, self._rewards)  # the rewards too, in compiled code
        rewards = dict(zip(self.possible_agents, self._rewards.tolist()))
        self._t += 1
        done = self._t >= self.steps
        observations = self._per_agent(obs)
        terminations = self._false.copy()
        truncations = (self._true if done else self._false).copy()
        infos = self._infos  # nothing to tell: the same empty dicts every step
        if done:
            self.agents = []
        return observations, rewards, terminations, truncations, infos

    def _per_agent(self, obs: np.ndarray) -> dict:
        rows = obs.copy()  # the world reuses its matrix; every agent's row stays as it was observed
        return dict(zip(self.possible_agents, rows))

    def close(self) -> None:
        self.agents = []


def bench_env(repetitions: int = 5, steps: int = 2000, n_robots: int = 30, seed: int = 0) -> dict:
    """µs per ``ForagingEnv.step`` against ``World.step`` on the same episode and the same actions (drawn
    once, uniform in the action space), medians of ``repetitions``; building the actions is not timed."""
    import statistics
    import time

    rng = generator(seed)
    raw = rng.uniform([-MAX_WHEEL, -MAX_WHEEL, -1.0], [MAX_WHEEL, MAX_WHEEL, 1.0], (steps, n_robots, 3))
    env = ForagingEnv(n_robots, steps)
    per_step = [dict(zip(env.possible_agents, a)) for a in raw]
    wheels, gripper = raw[:, :, :2].copy(), raw[:, :, 2] > 0.0
    subtask = np.full(n_robots, -1, dtype=np.int64)
    world, env_us = World(WorldConfig(n_robots=n_robots)), []
    world_us, api_us = [], []
    for rep in range(repetitions):
        world.reset(seed + rep)
        t0 = time.perf_counter()
        for t in range(steps):
            world.step(wheels[t], gripper[t], subtask)
        world_us.append((time.perf_counter() - t0) / steps * 1e6)
        env.reset(seed + rep)
        t0 = time.perf_counter()
        for actions in per_step:
            env.step(actions)
        env_us.append((time.perf_counter() - t0) / steps * 1e6)
        api_us.append(_api_only(env, per_step))
    w, e, api = statistics.median(world_us), statistics.median(env_us), statistics.median(api_us)
    return {
        "benchmark": "env",
        "robots": n_robots,
        "steps": steps,
        "repetitions": repetitions,
        "us_world_step_median": round(w, 2),
        "us_env_step_median": round(e, 2),
        "ratio": round(e / w, 3),
        "us_api_only_median": round(api, 2),
        "api_only_ratio": round(api / w, 3),
        "us_world_step_runs": [round(v, 2) for v in world_us],
        "us_env_step_runs": [round(v, 2) for v in env_us],
        "us_api_only_runs": [round(v, 2) for v in api_us],
    }


def _api_only(env: ForagingEnv, per_step: list[dict]) -> float:
    """µs per step of what the ParallelEnv API itself asks, without the world: the actions' dict into one
    matrix, and the observations, rewards, terminations and truncations out as per-agent dicts."""
    import time

    agents, obs, rewards = env.possible_agents, env.world.obs, env._rewards
    t0 = time.perf_counter()
    for actions in per_step:
        np.array([actions[agent] for agent in agents], dtype=np.float64)
        dict(zip(agents, rewards.tolist()))
        dict(zip(agents, obs.copy()))
        env._false.copy()
        env._false.copy()
    return (time.perf_counter() - t0) / len(per_step) * 1e6
