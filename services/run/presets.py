"""Experiment presets (SPEC §7) and the overrides a user may apply to them."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

from services.es.state import ESParams
from services.es.strategy import DEFAULT_STRATEGY, STRATEGY_NAMES
from worker.errors import ConfigError, clipped, shown
from worker.names import PresetName


@dataclass(frozen=True)
class Budget:
    """How hard one population of one stage is evolved."""

    mu: int
    lam: int
    generations: int
    episodes: int
    """Episodes averaged per fitness (paper: 5)."""
    heldout: int
    """Held-out layouts on which a stage's champion is chosen (never used in training)."""


@dataclass(frozen=True)
class Preset:
    name: str
    composite: Budget
    """The three subtask stages (exploration, decomposition, transportation)."""
    allocation: Budget
    """The arbitrator's stage."""
    single: Budget
    steps_subtask: int
    """M for exploration, decomposition, transportation."""
    steps_full: int
    """M for allocation and the single controllers."""
    common_layouts: bool = True
    """All offspring of a generation meet the same layouts (common random numbers)."""
    collision_weight: float | None = None
    """w in F_ex = ΣP_s/M − w·C; None: 1/N, collisions per robot (SPEC v2); 1 is SPEC v1's swarm total."""
    strategy: str = DEFAULT_STRATEGY
    """The evolution strategy of every stage (services/es): the paper's (μ,λ)-ES, or CMA-ES."""
    sigma0: float | None = None
    """The initial step size of every stage; None: the strategy's own (0.05, or CMA-ES's 0.3)."""
    f2_bootstrap: float | None = None
    """The weight of F2's two bootstrapping terms (Eq. 5: 0.1·ΣP_s/M + 0.1·ΣD_rp); None: the paper's 0.1."""


PRESETS: dict[str, Preset] = {
    PresetName.PAPER: Preset(
        PresetName.PAPER,
        Budget(15, 100, 500, 5, 20),
        Budget(15, 100, 500, 5, 20),
        Budget(60, 400, 500, 5, 20),
        3000,
        6000,
    ),
    # v2: the arbitrator and the single networks train on the paper's 6000 steps, since no package is
    # unpacked within 3000 and a shorter episode selects against decomposition (SPEC §7).
    PresetName.SMALL: Preset(
        PresetName.SMALL, Budget(5, 30, 20, 2, 10), Budget(10, 50, 20, 2, 10), Budget(20, 120, 20, 2, 10), 1500, 6000
    ),
    PresetName.SMOKE: Preset(
        PresetName.SMOKE, Budget(2, 4, 2, 1, 2), Budget(2, 4, 2, 1, 2), Budget(2, 4, 2, 1, 2), 100, 200
    ),
}

# Overrides a user can give (HTTP body, CLI, comparison --set), defined once: name → (low, high) for an
# integer or a float (a float range takes any finite number), None for true/false, a tuple of names for a
# choice. The bounds limit what
# one run may ask to compute; the paper preset fits inside, and SWARMEVO_MAX_RUN_WORLD_STEPS caps the product.
OVERRIDES = {
    "mu": (1, 1000),
    "lam": (1, 1000),
    "generations": (1, 10_000),
    "episodes": (1, 20),
    "heldout": (1, 100),
    "steps_subtask": (1, 100_000),
    "steps_full": (1, 100_000),
    "common_layouts": None,
    "collision_weight": (0.0, 100.0),
    "strategy": STRATEGY_NAMES,
    "sigma0": (0.0001, 2.0),
    "f2_bootstrap": (0.0, 10.0),
    # the arbitrator's stage alone (the composite arms' allocation); these win over mu, lam, … for it
    "allocation_mu": (1, 1000),
    "allocation_lam": (1, 1000),
    "allocation_generations": (1, 10_000),
    "allocation_episodes": (1, 20),
}
ALLOCATION_PREFIX = "allocation_"
MU_LAMBDA_SIGMA_RANGE = (ESParams.sigma_min, ESParams.sigma_max)
OVERRIDE_HELP = {
    "collision_weight": "w in F_ex = ΣP_s/M − w·C (SPEC v2 default: 1/N)",
    "strategy": "the evolution strategy: the paper's (μ,λ)-ES (default) or CMA-ES",
    "f2_bootstrap": "the weight of F2's bootstrapping terms ΣP_s/M and ΣD_rp (paper: 0.1); F2 arms only",
    "sigma0": "the initial step size σ₀ (default 0.05 for the (μ,λ)-ES, which keeps σ in 0.0001..0.2; 0.3 for CMA-ES)",
    **{
        f"{ALLOCATION_PREFIX}{k}": f"{k} of the arbitrator's stage alone"
        for k in ("mu", "lam", "generations", "episodes")
    },
}


def is_choice(bounds) -> bool:
    return isinstance(bounds, tuple) and all(isinstance(b, str) for b in bounds)


def _is_number(name: str) -> bool:
    """An override with a float range takes any finite number in it, stored as a float (1 → 1.0)."""
    bounds = OVERRIDES[name]
    return bounds is not None and not is_choice(bounds) and isinstance(bounds[0], float)


def resolve(preset: str, overrides: dict | None = None) -> Preset:
    """The named preset with ``overrides`` applied; an unknown name or a bad value names the field."""
    if preset not in PRESETS:
        raise ConfigError("preset", f"must be one of {tuple(PRESETS)}, got {shown(preset)}")
    p = PRESETS[preset]
    overrides = dict(overrides or {})
    for name, value in overrides.items():
        if name not in OVERRIDES:
            raise ConfigError(f"overrides.{clipped(name)}", f"unknown override; known: {sorted(OVERRIDES)}")
        bounds = OVERRIDES[name]
        if bounds is None:
            if not isinstance(value, bool):
                raise ConfigError(f"overrides.{clipped(name)}", f"must be true or false, got {shown(value)}")
        elif is_choice(bounds):
            if value not in bounds or not isinstance(value, str):
                raise ConfigError(f"overrides.{clipped(name)}", f"must be one of {bounds}, got {shown(value)}")
        elif _is_number(name):
            if (
                isinstance(value, bool)
                or not isinstance(value, (int, float))
                or not math.isfinite(value)
                or not bounds[0] <= value <= bounds[1]
            ):
                raise ConfigError(
                    f"overrides.{clipped(name)}", f"must be a number in {bounds[0]}..{bounds[1]}, got {shown(value)}"
                )
        elif isinstance(value, bool) or not isinstance(value, int) or not bounds[0] <= value <= bounds[1]:
            raise ConfigError(
                f"overrides.{clipped(name)}", f"must be an integer in {bounds[0]}..{bounds[1]}, got {shown(value)}"
            )
    budget_fields = {f.name for f in fields(Budget)}
    budget = {k: v for k, v in overrides.items() if k in budget_fields}
    allocation = {
        **budget,
        **{k[len(ALLOCATION_PREFIX) :]: v for k, v in overrides.items() if k.startswith(ALLOCATION_PREFIX)},
    }
    rest = {
        k: float(v) if _is_number(k) else v
        for k, v in overrides.items()
        if k not in budget_fields and not k.startswith(ALLOCATION_PREFIX)
    }
    # lam ≥ mu is checked by the experiment, for the budget its stages use (services/run/experiment.py).
    out = replace(
        p,
        composite=replace(p.composite, **budget),
        allocation=replace(p.allocation, **allocation),
        single=replace(p.single, **budget),
        **rest,
    )
    return out


def check_sigma0(sigma0: float | None, strategy: str, field: str = "overrides.sigma0") -> None:
    """σ₀ for a stage evolved by ``strategy``: the (μ,λ)-ES keeps σ within its bounds, so σ₀ must start there."""
    if (
        sigma0 is not None
        and strategy == DEFAULT_STRATEGY
        and not MU_LAMBDA_SIGMA_RANGE[0] <= sigma0 <= MU_LAMBDA_SIGMA_RANGE[1]
    ):
        raise ConfigError(
            field,
            f"the (μ,λ)-ES keeps σ within {MU_LAMBDA_SIGMA_RANGE[0]:g}.."
            f"{MU_LAMBDA_SIGMA_RANGE[1]:g}, so σ₀ must be in it, got {shown(sigma0)}",
        )


def parse_overrides(items: list[str]) -> dict:
    """``NAME=VALUE`` pairs of ``--set`` (every command that takes one): integers, numbers, true/false, else
    text; ``preset_with`` then checks each against OVERRIDES."""
    out: dict = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name:
            raise ConfigError("--set", f"expects NAME=VALUE, got {shown(item)}")
        out[name] = (value == "true") if value in ("true", "false") else _int_or_text(value)
    return out


def _int_or_text(value: str):
    for kind in (int, float):
        try:
            return kind(value)
        except ValueError:
            pass
    return value
