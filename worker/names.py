"""The names users and every layer share, defined once: experiments, stages (tasks) and final fitness.

Each is a StrEnum, so a member is the string it names: it compares, hashes, formats and serialises as that
string (the CLI choices, the API schemas, the database values and JSON all see plain names), and its repr
is the string's, so messages read "must be one of ('composite', …)". tests/test_names.py fails if one of
these names is spelled as a string literal anywhere else in the code.
"""

from __future__ import annotations

from enum import StrEnum


class Name(StrEnum):
    def __repr__(self) -> str:
        return repr(self.value)


class Experiment(Name):
    COMPOSITE = "composite"
    SINGLE_A = "single-a"
    SINGLE_B = "single-b"


class Stage(Name):
    """What one evolution stage trains (an artefact's ``task``): a subtask, the arbitrator, or a single network."""

    EXPLORATION = "exploration"
    DECOMPOSITION = "decomposition"
    TRANSPORTATION = "transportation"
    ALLOCATION = "allocation"
    SINGLE_A = "single-a"
    SINGLE_B = "single-b"


class FinalFitness(Name):
    """The fitness of a whole run's top stage (SPEC §5): F1 or F2."""

    F1 = "F1"
    F2 = "F2"


class PresetName(Name):
    """The budgets of SPEC §6–7 (services/run/presets.py)."""

    PAPER = "paper"
    SMALL = "small"
    SMOKE = "smoke"


SUBTASKS = (Stage.EXPLORATION, Stage.DECOMPOSITION, Stage.TRANSPORTATION)
"""The three subtasks of the task partition, in the order of their labels (worker/sim/observation.py)."""
EXPERIMENTS = tuple(Experiment)
FINAL_FITNESS = tuple(FinalFitness)
STAGES = tuple(Stage)
PRESET_NAMES = tuple(PresetName)
