"""SPEC §10's conditions: failures, sensor and actuator noise, swarm size at the same density; each seeded and
deterministic, each off by default, and the compiled loop gives the bits of a step at a time under each."""

import math

import numpy as np
import pytest

from worker.controllers.artefact import elman_artefact
from worker.controllers.swarm import SingleController
from worker.episode_loop import run_program
from worker.errors import ConfigError
from worker.seeding import generator
from worker.sim import observation as ob
from worker.sim.conditions import SCALED_ARENA, with_robots
from worker.sim.config import WorldConfig, replace_config
from worker.sim.kernels import NOISY_COLUMNS
from worker.sim.layout import sample_layout
from worker.sim.world import World

GENOME = generator(11).uniform(-1, 1, 883)
EXACT = [ob.NEST_BEARING, ob.DECOMP_BEARING, ob.HOLDING]


def _controller(world):
    return SingleController(elman_artefact("single-b", GENOME, 0.05), world.config.n_robots)


def _roll(config, seed=5, steps=300, compiled=False):
    """(each step's observation and poses, the result) of the single-b network in ``config``."""
    w = World(config)
    ctl = _controller(w)
    obs = w.reset(seed)
    ctl.reset()
    frames = [obs.copy()]
    if compiled:
        for n in (1, 120, steps - 121):  # slices across the failure step of the tests below
            obs = run_program(w, ctl.program, n)
        frames.append(np.concatenate([obs.ravel(), w.robot_pos.ravel(), w.res_pos.ravel()]))
        return frames, w.result(), w
    for _ in range(steps):
        obs = w.step(*ctl.act(obs))
        frames.append(np.concatenate([obs.ravel(), w.robot_pos.ravel(), w.res_pos.ravel()]))
    return frames, w.result(), w


CONDITIONS = {
    "failures": {"failures": 8, "failure_step": 100},
    "first-failures": {"failures": 3, "failure_step": 50, "failures_first": True},
    "sensor-noise": {"sensor_noise": 0.1},
    "actuator-noise": {"actuator_noise": 0.2},
    "all": {"failures": 5, "failure_step": 77, "sensor_noise": 0.05, "actuator_noise": 0.05},
}


@pytest.mark.parametrize("name", CONDITIONS)
def test_a_condition_is_deterministic_and_the_compiled_loop_gives_its_bits(name):
    config = replace_config(WorldConfig(), **CONDITIONS[name])
    a, ra, _ = _roll(config)
    b, rb, _ = _roll(config)
    assert [x.tobytes() for x in a] == [y.tobytes() for y in b] and ra == rb
    c, rc, _ = _roll(config, compiled=True)
    assert c[-1].tobytes() == a[-1].tobytes() and rc == ra
    plain, rp, _ = _roll(WorldConfig())
    assert a[-1].tobytes() != plain[-1].tobytes()  # the condition did something


def test_the_conditions_are_off_by_default_and_keep_the_layout():
    config = replace_config(WorldConfig(), **CONDITIONS["all"])
    plain = sample_layout(WorldConfig(), generator(3, 0))
    other = World(config)
    other.reset(3)
    assert other.layout.robot_pos.tobytes() == plain.robot_pos.tobytes()
    assert other.layout.resource_pos.tobytes() == plain.resource_pos.tobytes()
    d = WorldConfig()
    assert (d.failures, d.sensor_noise, d.actuator_noise, d.failures_first) == (0, 0.0, 0.0, False)


@pytest.mark.parametrize("first", [False, True])
def test_failed_robots_stop_for_good_at_their_step_and_the_others_do_not_notice_before(first):
    k, t = 6, 100
    config = replace_config(WorldConfig(), failures=k, failure_step=t, failures_first=first)
    failed, _, w = _roll(config, steps=t + 150)
    plain, _, _ = _roll(WorldConfig(), steps=t + 150)
    # up to the failure step, the episode is the plain one, bit for bit
    assert [x.tobytes() for x in failed[: t + 1]] == [y.tobytes() for y in plain[: t + 1]]
    # step t is the first with the robots stopped: Chipmunk moves bodies before it solves the step's new
    # velocities, so a command changes positions from the next step on, as any command does
    assert failed[t + 1].tobytes() == plain[t + 1].tobytes() and failed[t + 2].tobytes() != plain[t + 2].tobytes()
    probe = World(config)
    ctl = _controller(probe)
    obs = probe.reset(5)
    for _ in range(t):
        obs = probe.step(*ctl.act(obs))
    assert not probe._failed.any()
    probe.step(*ctl.act(obs))
    assert probe._failed.sum() == k
    n = config.n_robots
    dead = np.flatnonzero(w._failed)
    assert len(dead) == k
    if first:
        assert dead.tolist() == list(range(k))
    else:
        assert dead.tolist() != list(range(k))  # drawn by the failure stream (this seed does not draw 0 … 5)
        again = World(config)
        again.reset(5)
        assert again._failing.tolist() == dead.tolist()  # the same seed draws the same robots
    obs_width = n * ob.N_OBS
    pos = np.array([failed[s][obs_width : obs_width + 2 * n].reshape(n, 2) for s in range(t + 1, len(failed))])
    speed = np.hypot(*(pos[1:] - pos[:-1]).transpose(2, 0, 1))  # (steps, robots), m per step
    # a failed robot brakes to a stop within a few steps (its drive's force cap) and then moves only when
    # something pushes it; the others go on driving
    assert np.all(np.median(speed[15:, dead], axis=0) < 1e-4)
    alive = np.setdiff1d(np.arange(n), dead)
    assert np.median(speed[15:, alive]) > 0.02
    assert not np.any(w.holding[dead] >= 0)  # the gripper is off: nothing held


def test_a_failed_robot_drops_what_it_holds():
    from tests.worker.sim.helpers import small_world

    w, _ = small_world(
        [(20.0, 20.0, 0.0), (30.0, 10.0, 0.0)],
        resources=[(20.35, 20.0)],
        failures=1,
        failure_step=3,
        failures_first=True,
    )
    hold = (np.zeros((2, 2)), np.ones(2, dtype=bool), np.zeros(2, dtype=np.int64))
    for _ in range(3):  # steps 0, 1, 2: it takes the resource and holds it
        w.step(*hold)
        assert w.holding[0] == 0
    w.step(*hold)  # step 3: it has failed, and drops it
    assert w.holding[0] == -1 and w.res_state[0] == ob.FREE


def test_sensor_noise_reaches_the_sensed_inputs_only_and_stays_in_their_ranges():
    sigma = 0.5
    noisy = World(replace_config(WorldConfig(), sensor_noise=sigma))
    plain = World()
    a, b = noisy.reset(9).copy(), plain.reset(9).copy()
    assert a[:, EXACT].tobytes() == b[:, EXACT].tobytes()
    diff = (a - b)[:, NOISY_COLUMNS]
    assert np.mean(diff != 0.0) > 0.5  # an input clipped at its bound may be left as it was
    low = np.where(np.isin(NOISY_COLUMNS, [ob.ROBOT_BEARING, ob.PACKAGE_BEARING, ob.RESOURCE_BEARING]), -1.0, 0.0)
    assert np.all(a[:, NOISY_COLUMNS] >= low) and np.all(a[:, NOISY_COLUMNS] <= 1.0)
    faint = World(replace_config(WorldConfig(), sensor_noise=0.01)).reset(9)[:, NOISY_COLUMNS]
    assert 0 < np.abs(faint - b[:, NOISY_COLUMNS]).max() < 0.06  # N(0, σ²): within 6σ


def test_actuator_noise_scales_each_commanded_wheel_speed():
    from tests.worker.sim.helpers import small_world

    speeds = []
    for sigma in (0.0, 0.3):
        w, _ = small_world([(20.0, 20.0, 0.0)], actuator_noise=sigma)
        for _ in range(50):
            w.step(np.array([[2.0, 2.0]]), np.zeros(1, dtype=bool), np.zeros(1, dtype=np.int64))
        speeds.append((w.robot_pos[0].copy(), w.robot_angle[0]))
    (p0, a0), (p1, a1) = speeds
    assert abs(a0) < 1e-9 and abs(a1) > 1e-3  # unequal wheels turn the noisy robot
    assert not np.allclose(p0, p1)


def test_conditions_are_checked():
    for bad, field in (
        ({"failures": 31}, "failures"),
        ({"failures": -1}, "failures"),
        ({"sensor_noise": -0.1}, "sensor_noise"),
        ({"actuator_noise": math.nan}, "actuator_noise"),
        ({"sensor_noise": 11.0}, "sensor_noise"),
        ({"failures_first": 1}, "failures_first"),
        ({"failure_step": -5}, "failure_step"),
    ):
        with pytest.raises(ConfigError) as err:
            replace_config(WorldConfig(), **bad)
        assert err.value.field == field


def test_a_swarm_at_the_same_density_scales_the_arena_and_the_objects():
    paper = WorldConfig()
    same = with_robots(paper, 90)
    assert (same.n_robots, same.arena_width, same.n_resources) == (90, 60.0, 10)
    big = with_robots(paper, 60, SCALED_ARENA)
    s = math.sqrt(2)
    assert big.arena_width == pytest.approx(60 * s) and big.arena_height == pytest.approx(40 * s)
    assert (big.n_resources, big.n_packages) == (20, 10)
    assert big.decomp_center == pytest.approx((50 * s, 20 * s)) and big.nest_width == pytest.approx(10 * s)
    density = [c.n_robots / (c.arena_width * c.arena_height) for c in (paper, big)]
    assert density[0] == pytest.approx(density[1])
    for n in (10, 20, 90):
        c = with_robots(paper, n, SCALED_ARENA)
        sample_layout(c, generator(1, 0))  # its objects can be placed
        World(c).reset(1)
    with pytest.raises(ConfigError) as err:
        with_robots(paper, 2, SCALED_ARENA)
    assert err.value.field == "n_robots" and "2 robots" in err.value.message
    with pytest.raises(ConfigError):
        with_robots(paper, 30, "bigger")
