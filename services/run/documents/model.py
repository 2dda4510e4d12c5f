"""An experiment document (format ``swarmevo.experiment/1``) once read and checked: the world, the task tree,
each node's evolution, the seed (parse.py reads it; compile.py turns it into stage plans)."""

from __future__ import annotations

from dataclasses import dataclass, field

from worker.protocols import ARBITRATOR_NODE, LEAF_NODE
from worker.protocols import DRIVES as _DRIVES

FORMAT = "swarmevo.experiment/1"
LEAF, ARBITRATOR = LEAF_NODE, ARBITRATOR_NODE
DRIVES = _DRIVES
"""When a node's candidate drives a robot while it is trained (SPEC §4): on every robot, where a package is
in camera range, where the robot holds or sees a free resource, or where either holds. Elsewhere
``otherwise`` (another node's frozen champion) drives."""
GRIPS = ("off", "on", "output")
"""A leaf's gripper: always off, always on, or on while the network's third output is positive (SingleB)."""


@dataclass(frozen=True)
class Network:
    inputs: tuple[str, ...]
    """Observations by name (worker/sim/observation.py); an arbitrator's are the counts and its own outputs."""
    hidden: int
    outputs: int
    """Two wheels, and the gripper for a leaf whose gripper is its output."""


@dataclass(frozen=True)
class Fitness:
    term: str
    """A named fitness of SPEC §5 (F_ex, F_de, F_tr, F1, F2)."""
    collision_weight: float | None = None
    """w of F_ex; None: 1/N (SPEC v2)."""


@dataclass(frozen=True)
class Evolution:
    """A node's evolution; every field left None takes the preset's value for the node's role."""

    mu: int | None = None
    lam: int | None = None
    generations: int | None = None
    episodes: int | None = None
    heldout: int | None = None
    steps: int | None = None
    strategy: str | None = None
    common_layouts: bool | None = None


@dataclass(frozen=True)
class Training:
    drives: str = "always"
    """One of DRIVES."""
    otherwise: str | None = None
    """The node whose frozen champion drives where the candidate does not."""


@dataclass(frozen=True)
class Node:
    name: str
    kind: str
    network: Network
    fitness: Fitness
    evolution: Evolution = field(default_factory=Evolution)
    training: Training = field(default_factory=Training)
    grip: str = "off"
    """Leaves only."""
    task: str = ""
    """Leaves only: what the leaf does (exploration, decomposition, transportation): its gripper, its outputs
    and the subtask its robots are counted in."""
    children: tuple[Node, ...] = ()
    """Arbitrators only: the nodes it picks among, in the order of its outputs."""

    def walk(self):
        """This node and every node below it, children before their parent (the order they are evolved)."""
        for child in self.children:
            yield from child.walk()
        yield self


@dataclass(frozen=True)
class Document:
    name: str
    seed: int
    preset: str
    world: dict
    """WorldConfig fields that differ from the defaults (worker/sim/config.py)."""
    tree: Node
    description: str = ""
