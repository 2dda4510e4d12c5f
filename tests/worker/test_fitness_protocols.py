import math

import numpy as np
import pytest

from tests.worker.sim.helpers import small_world
from worker.controllers.artefact import composite_artefact, elman_artefact
from worker.controllers.elman import ElmanShape
from worker.controllers.tasks import allocation_inputs
from worker.fitness import FITNESS
from worker.protocols import RuleAllocation, protocol
from worker.sim import observation as ob
from worker.sim.metrics import EpisodeResult


def _result(**kw):
    base = dict(
        steps=100,
        resources_collected=2,
        packages_unpacked=1,
        coverage=30.0,
        collisions=4,
        sum_d_ir=12.5,
        sum_d_rp=6.0,
        r_decomposition=40,
        r_transportation=10,
        steps_exploration=0,
        steps_decomposition=0,
        steps_transportation=0,
    )
    base.update(kw)
    return EpisodeResult(**base)


def test_fitness_functions_follow_equations_1_to_5():
    r = _result()
    assert FITNESS["F_ex"](r) == pytest.approx(30.0 - 4 / 30)  # v2: collisions per robot of the paper's 30
    assert FITNESS["F_de"](r) == 6.0 + 40
    assert FITNESS["F_tr"](r) == 12.5 + 10
    assert FITNESS["F1"](r) == 12.5
    assert FITNESS["F2"](r) == pytest.approx(12.5 + 0.1 * 30.0 + 0.1 * 6.0)


def test_a_package_pushed_a_known_distance_gives_that_d_rp():
    robots = [(33.0, 19.7, 0.0), (33.0, 20.3, 0.0), (5.0, 5.0, 0.0)]
    w, _ = small_world(robots, packages=[(34.5, 20.0, 0.0)])
    wheels = np.zeros((3, 2))
    wheels[:2] = 5.0
    for _ in range(150):
        w.step(wheels, np.zeros(3, bool), np.zeros(3, np.int64))
    before = 50.0 - 34.5 - 4.0  # distance to the area's edge before …
    after = math.dist(w.pkg_pos[0], (50.0, 20.0)) - 4.0  # … and after
    r = w.result()
    assert r.sum_d_rp == pytest.approx(before - after)
    assert r.sum_d_rp > 1.0
    assert FITNESS["F_de"](r) == pytest.approx(r.sum_d_rp)  # not all unpacked: R = 0


def _net(task, n):
    return elman_artefact(task, np.random.default_rng(0).uniform(-1, 1, n), 0.05)


def test_decomposition_protocol_drives_with_the_candidate_only_near_packages():
    robots = [(30.0, 20.0, 0.0), (20.0, 35.0, 0.0)]  # the package is in range of robot 0 only
    w, obs = small_world(robots, packages=[(35.0, 20.0, 0.0)])
    ctl = protocol("decomposition", _net("decomposition", 262), {"exploration": _net("exploration", 232)}, 2)
    ctl.reset()
    _, gripper, subtask = ctl.act(obs)
    assert list(subtask) == [ob.DECOMPOSITION, ob.EXPLORATION]
    assert not gripper.any()


def test_transportation_protocol_grips_only_while_the_candidate_drives():
    robots = [(30.0, 20.0, 0.0), (20.0, 35.0, 0.0)]
    w, obs = small_world(robots, resources=[(33.0, 20.0)])
    ctl = protocol("transportation", _net("transportation", 252), {"exploration": _net("exploration", 232)}, 2)
    ctl.reset()
    _, gripper, subtask = ctl.act(obs)
    assert list(subtask) == [ob.TRANSPORTATION, ob.EXPLORATION]
    assert list(gripper) == [True, False]


def test_rule_allocation_gives_each_robot_the_leaf_its_situation_calls_for():
    # robot 0 sees a resource and a package (transport first), 1 a package only, 2 nothing
    robots = [(30.0, 20.0, 0.0), (40.0, 10.0, 0.0), (20.0, 35.0, 0.0)]
    w, obs = small_world(robots, resources=[(33.0, 21.5)], packages=[(35.0, 16.0, 0.0)])
    leaves = [_net("exploration", 232), _net("decomposition", 262), _net("transportation", 252)]
    genes = ElmanShape(len(allocation_inputs(3)), 10, 3).n_genes
    composite = composite_artefact(np.zeros(genes), 0.05, leaves)
    ctl = RuleAllocation(composite, 3)
    ctl.reset()
    assert obs[0, ob.N_RESOURCES] > 0 and obs[0, ob.N_PACKAGES] > 0 and obs[1, ob.N_PACKAGES] > 0
    assert obs[1, ob.N_RESOURCES] == 0 and obs[2, ob.N_PACKAGES] == obs[2, ob.N_RESOURCES] == 0
    _, gripper, subtask = ctl.act(obs)
    assert list(subtask) == [ob.TRANSPORTATION, ob.DECOMPOSITION, ob.EXPLORATION]
    assert list(gripper) == [True, False, False]
    # it decides from the counts alone: the holding flag, which no arbitrator sees, changes nothing
    blind = obs.copy()
    blind[:, ob.HOLDING] = [0.0, 1.0, 1.0]
    _, _, subtask = ctl.act(blind)
    assert list(subtask) == [ob.TRANSPORTATION, ob.DECOMPOSITION, ob.EXPLORATION]
    with pytest.raises(ValueError, match="composite"):
        RuleAllocation(leaves[0], 3)
