"""The rows of a comparison's table by name, in one place for the run, the report and the figures: an arm,
an ablation's variant of an arm (``<arm>+<variant>``), the rule allocation over an arm's leaves, the
scripted policy; and which experiment an arm is."""

from __future__ import annotations

import numpy as np

from services.experiments.paper_comparison.arms import PAPER
from worker.names import Experiment, FinalFitness

SCRIPTED = "scripted reference"
_RULE_HEAD, _RULE_TAIL = "rule allocation over ", "'s leaves"


def rule_row(arm: str) -> str:
    """The reference row of a composite arm: its evolved leaves under the hand-written allocation."""
    return f"{_RULE_HEAD}{arm}{_RULE_TAIL}"


def is_rule(name: str) -> bool:
    return name.startswith(_RULE_HEAD) and name.endswith(_RULE_TAIL)


def owner(name: str) -> str:
    """The arm a row belongs to: a rule row's arm, else the row itself."""
    return name[len(_RULE_HEAD) : -len(_RULE_TAIL)] if is_rule(name) else name


def base_of(summary, name: str) -> str | None:
    """The arm whose setting a variant row (or the rule row over a variant's leaves) varies; None for an arm,
    its rule row and the scripted policy. Read from the arms the summary records; a summary written before
    it recorded variants is read by the name (a document's arm may have a '+' in its name)."""
    arm = owner(name)
    kinds = (summary.get("arm_kinds") or {}).get(arm) or {}
    if "variant_of" in kinds:
        return kinds["variant_of"]
    return arm.split("+", 1)[0] if "+" in arm else None


def is_variant(summary, name: str) -> bool:
    return base_of(summary, name) is not None


def experiment_of(summary, arm: str) -> str:
    """An arm's experiment: recorded for every arm run (a document's name says nothing), else read from a
    paper arm's name."""
    kinds = summary.get("arm_kinds") or {}
    if arm in kinds:
        return kinds[arm]["experiment"]
    return Experiment.COMPOSITE if arm.startswith(Experiment.COMPOSITE) else arm.rsplit("-", 1)[0]


def is_composite(summary, arm: str) -> bool:
    return experiment_of(summary, arm) == Experiment.COMPOSITE


def is_single(summary, arm: str) -> bool:
    return experiment_of(summary, arm) in (Experiment.SINGLE_A, Experiment.SINGLE_B)


def paper_value(summary, name: str) -> tuple[float, float] | None:
    """The paper's mean (resources, packages) for a paper arm's row: a composite arm's of its Fig. 5, a single
    arm's about 10 resources and none unpacked (its text); None for rule rows, variants and other arms."""
    if is_rule(name) or is_variant(summary, name):
        return None
    exp, _, fit = name.rpartition("-")
    if fit not in tuple(FinalFitness):
        return None
    if is_single(summary, name):
        return (10.0, 0.0)
    return PAPER.get((exp, fit)) if is_composite(summary, name) else None


def mean_sd(values: list[float]) -> tuple[float, float]:
    """Mean and sample sd (0 for one value): over trials, or over layouts for the scripted policy."""
    return (float(np.mean(values)), float(np.std(values, ddof=1)) if len(values) > 1 else 0.0)


def trials(summary, name: str) -> list[tuple[int, dict]]:
    """A row's trials as (trial, its entry), in trial order; an entry without its number (a summary written
    before entries carried it) is numbered by its place. Empty for a row not made of trials (the scripted
    policy)."""
    entries = summary["table"][name].get("trials") or []
    return sorted(((e.get("trial", i), e) for i, e in enumerate(entries)), key=lambda te: te[0])


def trial_values(summary, name: str, key: str, only: set[int] | None = None) -> list[float]:
    """A row's value of ``key`` in every trial (of ``only`` where given), in trial order: the champion's
    mean over the report layouts, or for a rule row its arm's leaves' under the rule allocation."""
    field = f"rule_{key}" if is_rule(name) else key
    return [e[field] for t, e in trials(summary, name) if only is None or t in only]


def seeds(summary, name: str) -> list[int] | None:
    """The run seeds of a row's trials: recorded with each trial, else this folder's first seed + the trial
    (None where neither is known: a baseline's row from before trials carried their seed)."""
    entries = trials(summary, name)
    if all("seed" in e for _, e in entries):
        return [e["seed"] for _, e in entries]
    first = summary.get("first_seed")
    if first is None or summary["table"][name].get("baseline"):
        return None
    return [first + t for t, _ in entries]
