"""Presets and their overrides (services/run/presets.py)."""

import pytest

from services.run.experiment import ExperimentSpec
from services.run.presets import PRESETS, parse_overrides, resolve
from worker.errors import ConfigError
from worker.names import Experiment, FinalFitness, PresetName, Stage


def test_allocation_overrides_change_the_arbitrators_stage_alone():
    p = resolve(PresetName.SMALL, {"allocation_lam": 100, "allocation_episodes": 1, "generations": 5})
    small = PRESETS[PresetName.SMALL]
    assert (p.allocation.lam, p.allocation.episodes, p.allocation.mu) == (100, 1, small.allocation.mu)
    assert p.allocation.generations == 5 and p.composite.generations == 5  # the shared one applies to both
    assert (p.composite.lam, p.composite.episodes) == (small.composite.lam, small.composite.episodes)
    assert (p.single.lam, p.single.episodes) == (small.single.lam, small.single.episodes)
    # λ × episodes unchanged: the composite trial costs the same world steps (the budget ratio holds)
    plain = ExperimentSpec.make(Experiment.COMPOSITE, FinalFitness.F2, PresetName.SMALL, 0)
    moved = ExperimentSpec.make(Experiment.COMPOSITE, FinalFitness.F2, PresetName.SMALL, 0,
                                {"allocation_lam": 100, "allocation_episodes": 1})
    assert moved.world_steps() == plain.world_steps()
    plan = next(s for s in moved.stages() if s.stage == Stage.ALLOCATION)
    assert (plan.budget.lam, plan.budget.episodes) == (100, 1)


def test_bad_allocation_overrides_name_the_field():
    with pytest.raises(ConfigError, match="overrides.allocation_lam"):
        resolve(PresetName.SMALL, {"allocation_lam": 0})
    with pytest.raises(ConfigError, match="overrides.allocation_sigma: unknown override"):
        resolve(PresetName.SMALL, {"allocation_sigma": 1})


def test_set_pairs_are_parsed_as_the_commands_take_them():
    assert parse_overrides(["lam=100", "collision_weight=0.5", "common_layouts=true", "strategy=cma"]) == {
        "lam": 100, "collision_weight": 0.5, "common_layouts": True, "strategy": "cma"}
    with pytest.raises(ConfigError, match="--set: expects NAME=VALUE"):
        parse_overrides(["lam"])
