"""What the paper's comparison compares: its six arms (experiment × final fitness) and the paper's numbers."""

from __future__ import annotations

from dataclasses import dataclass

from worker.errors import ConfigError
from worker.names import Experiment, FinalFitness, Stage

ARMS = (
    (Experiment.COMPOSITE, FinalFitness.F1),
    (Experiment.COMPOSITE, FinalFitness.F2),
    (Experiment.SINGLE_A, FinalFitness.F1),
    (Experiment.SINGLE_A, FinalFitness.F2),
    (Experiment.SINGLE_B, FinalFitness.F1),
    (Experiment.SINGLE_B, FinalFitness.F2),
)
PAPER = {(Experiment.COMPOSITE, FinalFitness.F1): (22.96, 2.32), (Experiment.COMPOSITE, FinalFitness.F2): (25.64, 2.62)}
"""Fig. 5: resources collected and packages unpacked; every single network collected about 10, unpacked 0."""


@dataclass(frozen=True)
class Arm:
    experiment: str
    fitness: str
    variant: str = ""
    """An ablation's name for a changed setting of one of the six arms ("" for the arm itself): described
    beside its arm, never tested against the single arms."""

    @property
    def base(self) -> str:
        return f"{self.experiment}-{self.fitness}"

    named: str = ""
    """An experiment document's name, for an arm that is a document (``experiment compare``)."""
    root: str = ""
    """The stage of the arm's top champion when it is not the paper's (a document's root node)."""

    @property
    def top(self) -> str:
        """The stage whose champion is the arm's controller: its root."""
        if self.root:
            return self.root
        return Stage.ALLOCATION if self.experiment == Experiment.COMPOSITE else self.experiment

    @property
    def name(self) -> str:
        if self.named:
            return self.named
        return f"{self.base}+{self.variant}" if self.variant else self.base


def arms_for(fitness: tuple[str, ...], names: tuple[str, ...] | None = None) -> list[Arm]:
    """The arms of ``fitness``; with ``names``, only those (each must be one of the six)."""
    arms = [Arm(e, f) for e, f in ARMS if f in fitness]
    if names is None:
        return arms
    known = {a.name for a in arms}
    unknown = [n for n in names if n not in known]
    if unknown:
        raise ConfigError("arms", f"{unknown} are not among the arms of fitness {list(fitness)}: {sorted(known)}")
    return [a for a in arms if a.name in names]
