"""The conditions of an analysis: a grid over SPEC §10's swarm size, failures, noise and object counts, and
each condition's world for one champion.

A condition is absolute (30 robots, 5 failed, σ 0.1), so one key names it for every champion; a champion's
own condition is its evolved world with every condition off (a champion evolved under noise is compared
with itself without it). A grid value left empty means "the
champion's own" (its swarm size, its object counts).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

from worker.errors import ConfigError
from worker.sim.conditions import ARENAS, SAME_ARENA, with_robots
from worker.sim.config import MAX_NOISE, WorldConfig, replace_config

MAX_CONDITIONS = 1000
"""The most conditions one grid may have: an analysis is bounded work."""
MAX_ROBOTS, MAX_FAILURES, MAX_OBJECTS, MAX_FAILURE_STEP, MAX_VALUES = 1000, 1000, 2000, 10**7, 100
"""Bounds of a grid's values (MAX_VALUES: of one dimension), for the CLI, the api's schema and this module."""


@dataclass(frozen=True, order=True)
class Condition:
    robots: int
    failures: int = 0
    sensor_noise: float = 0.0
    actuator_noise: float = 0.0
    objects: tuple[int, int] | None = None
    """(resources, packages); None: the champion's own (scaled with the arena when the arena is)."""

    @property
    def key(self) -> str:
        objects = "own" if self.objects is None else f"{self.objects[0]}+{self.objects[1]}"
        return (
            f"robots={self.robots} failures={self.failures} sensor_noise={self.sensor_noise:g} "
            f"actuator_noise={self.actuator_noise:g} objects={objects}"
        )

    def as_dict(self) -> dict:
        return {
            "robots": self.robots,
            "failures": self.failures,
            "sensor_noise": self.sensor_noise,
            "actuator_noise": self.actuator_noise,
            "objects": list(self.objects) if self.objects is not None else None,
        }


@dataclass(frozen=True)
class Grid:
    """What an analysis varies (each tuple a dimension of the cross product) and how."""

    robots: tuple[int, ...] = ()
    arena: str = SAME_ARENA
    """How a swarm of another size is placed: in the champion's arena, or in one scaled to its density."""
    failures: tuple[int, ...] = (0,)
    failure_step: int = 0
    failures_first: bool = False
    sensor_noise: tuple[float, ...] = (0.0,)
    actuator_noise: tuple[float, ...] = (0.0,)
    objects: tuple[tuple[int, int], ...] = ()

    def __post_init__(self) -> None:
        if self.arena not in ARENAS:
            raise ConfigError("arena", f"must be one of {ARENAS}, got {self.arena!r}")
        _ints("robots", self.robots, 1, MAX_ROBOTS)
        _ints("failures", self.failures, 0, MAX_FAILURES, empty=False)
        _ints("failure_step", (self.failure_step,), 0, MAX_FAILURE_STEP)
        if not isinstance(self.failures_first, bool):
            raise ConfigError("failures_first", f"must be true or false, got {self.failures_first!r}")
        for name in ("sensor_noise", "actuator_noise"):
            values = getattr(self, name)
            if not values or any(
                isinstance(v, bool)
                or not isinstance(v, (int, float))
                or not math.isfinite(v)
                or not 0 <= v <= MAX_NOISE
                for v in values
            ):
                raise ConfigError(name, f"must be one or more σ in [0, {MAX_NOISE}], got {list(values)!r}")
        for pair in self.objects:
            if len(pair) != 2:
                raise ConfigError("objects", f"each entry is (resources, packages), got {pair!r}")
            _ints("objects", pair, 0, MAX_OBJECTS)
        for name in ("robots", "failures", "sensor_noise", "actuator_noise", "objects"):
            values = getattr(self, name)
            if len(set(values)) != len(values):
                raise ConfigError(name, f"names a value twice: {list(values)!r}")
        for name in ("sensor_noise", "actuator_noise"):  # a condition's key shows σ to 6 digits
            keys = [f"{v:g}" for v in getattr(self, name)]
            if len(set(keys)) != len(keys):
                raise ConfigError(name, f"has values that agree to 6 significant digits: {list(getattr(self, name))!r}")
        n = (
            max(len(self.robots), 1)
            * len(self.failures)
            * len(self.sensor_noise)
            * len(self.actuator_noise)
            * max(len(self.objects), 1)
        )
        if n > MAX_CONDITIONS:
            raise ConfigError("grid", f"has {n} conditions, more than an analysis may ({MAX_CONDITIONS})")

    def conditions(self, base: WorldConfig) -> list[Condition]:
        """The grid's conditions for a champion evolved in ``base``, its own condition first."""
        own = own_condition(base)
        out = [own]
        for robots, failures, sensor, actuator, objects in itertools.product(
            self.robots or (base.n_robots,),
            self.failures,
            self.sensor_noise,
            self.actuator_noise,
            self.objects or (None,),
        ):
            c = Condition(robots, failures, float(sensor), float(actuator), tuple(objects) if objects else None)
            if c != own:
                out.append(c)
        return out

    def world(self, base: WorldConfig, condition: Condition) -> WorldConfig:
        """``condition``'s world for a champion evolved in ``base``; a ConfigError names what cannot be."""
        changes: dict = {
            "sensor_noise": condition.sensor_noise,
            "actuator_noise": condition.actuator_noise,
            "failures": condition.failures,
            "failure_step": self.failure_step if condition.failures else 0,
            "failures_first": self.failures_first and condition.failures > 0,
        }
        if condition.objects is not None:
            changes.update(n_resources=condition.objects[0], n_packages=condition.objects[1])
        try:
            return replace_config(with_robots(base, condition.robots, self.arena), **changes)
        except ConfigError as exc:
            raise ConfigError("grid", f"condition {condition.key}: {exc.field} {exc.message}") from None

    def as_dict(self) -> dict:
        return {
            "robots": list(self.robots),
            "arena": self.arena,
            "failures": list(self.failures),
            "failure_step": self.failure_step,
            "failures_first": self.failures_first,
            "sensor_noise": list(self.sensor_noise),
            "actuator_noise": list(self.actuator_noise),
            "objects": [list(p) for p in self.objects],
        }

    @classmethod
    def from_dict(cls, data: dict) -> Grid:
        known = {
            "robots",
            "arena",
            "failures",
            "failure_step",
            "failures_first",
            "sensor_noise",
            "actuator_noise",
            "objects",
        }
        if not isinstance(data, dict):
            raise ConfigError("grid", f"must be an object, got {type(data).__name__}")
        unknown = sorted(set(data) - known)
        if unknown:
            raise ConfigError(f"grid.{unknown[0]}", f"unknown field; known: {', '.join(sorted(known))}")
        values = dict(data)
        for name in ("robots", "failures", "sensor_noise", "actuator_noise"):
            if name in values:
                if not isinstance(values[name], list):
                    raise ConfigError(f"grid.{name}", f"must be a list, got {values[name]!r}")
                values[name] = tuple(values[name])
        if "objects" in values:
            if not isinstance(values["objects"], list) or not all(isinstance(p, list) for p in values["objects"]):
                raise ConfigError("grid.objects", "must be a list of [resources, packages] pairs")
            values["objects"] = tuple(tuple(p) for p in values["objects"])
        try:
            return cls(**values)
        except ConfigError as exc:
            raise ConfigError(f"grid.{exc.field}" if exc.field != "grid" else "grid", exc.message) from None


def own_condition(base: WorldConfig) -> Condition:
    """A champion's own condition: its evolved world's swarm and objects, every condition off."""
    return Condition(base.n_robots)


def _ints(name: str, values, lo: int, hi: int, empty: bool = True) -> None:
    if (not empty and not values) or any(
        isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi for v in values
    ):
        raise ConfigError(
            name, f"must be {'' if empty else 'one or more '}integers in {lo}..{hi}, got {list(values)!r}"
        )
