"""Every number of a preset, as `swarmevo presets show` prints it and `GET /api/v1/presets` returns it: each
role's budget and episode length, the strategies' initial step sizes, and a trial's world steps per arm."""

from __future__ import annotations

from dataclasses import asdict, fields

from services.es.cma_es import SIGMA0_OF_RANGE
from services.es.mu_lambda import MU_LAMBDA_SIGMA0
from services.es.state import ESParams
from services.run.experiment import ExperimentSpec
from services.run.presets import PRESETS
from worker.names import EXPERIMENTS, FINAL_FITNESS, Experiment, Stage

ROLES = (
    ("subtasks", Experiment.COMPOSITE, "steps_subtask"),
    (Stage.ALLOCATION, Stage.ALLOCATION, "steps_full"),
    ("single", "single", "steps_full"),
)
"""A preset's roles (the three subtask stages, the arbitrator's stage, the single networks), each with the
Preset fields of its budget and its episode length."""


def describe(name: str) -> dict:
    preset = PRESETS[name]
    defaults = {f.name: f.default for f in fields(ESParams) if f.name.startswith(("sigma", "lower", "upper"))}
    return {
        "preset": name,
        "roles": {
            role: {**asdict(getattr(preset, budget)), "steps": getattr(preset, steps)} for role, budget, steps in ROLES
        },
        "common_layouts": preset.common_layouts,
        "collision_weight": preset.collision_weight,
        "strategy": preset.strategy,
        "sigma0": (
            {"mu-lambda": preset.sigma0, "cma": preset.sigma0}
            if preset.sigma0 is not None
            else {"mu-lambda": MU_LAMBDA_SIGMA0, "cma": SIGMA0_OF_RANGE * (defaults["upper"] - defaults["lower"])}
        ),
        "sigma_bounds": [defaults["sigma_min"], defaults["sigma_max"]],
        "world_steps": {e: ExperimentSpec.make(e, FINAL_FITNESS[0], name, 0).world_steps() for e in EXPERIMENTS},
    }


def lines(table: dict) -> list[str]:
    """The table as text, a line per role and one per cost."""
    out = [
        f"preset {table['preset']}: strategy {table['strategy']}, common layouts {table['common_layouts']}, "
        f"collision weight {table['collision_weight'] if table['collision_weight'] is not None else '1/N'}, "
        f"σ₀ {table['sigma0']['mu-lambda']:g} ((μ,λ)-ES, σ in {table['sigma_bounds'][0]:g}–"
        f"{table['sigma_bounds'][1]:g}) or {table['sigma0']['cma']:g} (CMA-ES)"
    ]
    for role, b in table["roles"].items():
        out.append(
            f"  {role:<10} μ {b['mu']:<3} λ {b['lam']:<4} generations {b['generations']:<4} episodes "
            f"{b['episodes']:<2} held-out {b['heldout']:<3} steps {b['steps']}"
        )
    for arm, steps in table["world_steps"].items():
        out.append(f"  one {arm} trial: {steps:.3g} world steps")
    return out
