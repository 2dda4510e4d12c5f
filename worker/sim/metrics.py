"""The result of one episode: every quantity SPEC §5 asks for, from which each fitness is computed."""

from __future__ import annotations

from dataclasses import asdict, dataclass


@dataclass(frozen=True)
class EpisodeResult:
    steps: int
    """M, the number of steps the episode ran."""
    resources_collected: int
    packages_unpacked: int
    coverage: float
    """ΣP_s / M: mean number of the 100 samples per step within camera range of a robot."""
    collisions: int
    """C: collisions that began between a robot and anything; a robot–robot contact counts once."""
    sum_d_ir: float
    """ΣD_ir: how much closer to the nest the single resources ended (SPEC §5)."""
    sum_d_rp: float
    """ΣD_rp: how much closer to the decomposition area the packages ended."""
    r_decomposition: int
    """M − t for the step t at which the last package was unpacked; 0 if not all were."""
    r_transportation: int
    """M − t for the first step t at which no single resource was left in the world; 0 if never."""
    steps_exploration: int
    """Robot-steps spent in each subtask."""
    steps_decomposition: int
    steps_transportation: int

    def as_dict(self) -> dict[str, float | int]:
        return asdict(self)
