"""The frozen description of the foraging world (SPEC §1–2).

Every number the physics or the sensors depend on lives here, so that a result can be traced to one
value object. Values marked (paper) come from the paper; the others are the project's (chosen) defaults.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from worker.errors import ConfigError
from worker.sim import observation as ob

MAX_NOISE = 10.0
"""The largest σ a noise condition takes: far past where any input means anything (all are clipped)."""


@dataclass(frozen=True)
class WorldConfig:
    # --- time -------------------------------------------------------------------------------------------
    dt: float = 0.02
    """Seconds per physics step; one physics step per control step (paper)."""

    # --- arena ------------------------------------------------------------------------------------------
    arena_width: float = 60.0
    """Arena spans x in [0, arena_width] (chosen)."""
    arena_height: float = 40.0
    """Arena spans y in [0, arena_height] (chosen)."""
    wall_thickness: float = 5.0
    """Walls are static boxes this thick, so nothing tunnels through or ends up outside."""
    nest_width: float = 10.0
    """The nest is x in [0, nest_width]; its open side is closed by the bollard barrier (chosen)."""
    bollard_radius: float = 0.1
    """Radius of the static discs that form the nest barrier (chosen)."""
    bollard_spacing: float = 1.0
    """Centre spacing of the bollards, first one at half a spacing from the wall (gap = spacing − 2·radius)."""
    decomp_center: tuple[float, float] = (50.0, 20.0)
    """Centre of the decomposition area, a region and not an obstacle (chosen)."""
    decomp_radius: float = 4.0
    """Radius of the decomposition area (chosen)."""

    # --- robots -----------------------------------------------------------------------------------------
    n_robots: int = 30
    """Robots in the swarm (paper)."""
    robot_radius: float = 0.25
    robot_mass: float = 1.0
    wheel_base: float = 0.5
    """Distance between the wheels of the differential drive (chosen)."""
    max_wheel_speed: float = 5.0
    """Each wheel speed is clipped to [−max, max] m/s (paper)."""
    drive_force: float = 20.0
    """Force cap of the pivot joint by which the control body drags the robot (chosen)."""
    drive_torque: float = 10.0
    """Torque cap of the gear joint by which the control body turns the robot (chosen)."""

    # --- sensors ----------------------------------------------------------------------------------------
    ir_count: int = 8
    """IR rays at heading + k·45° (paper: 8); fixed, since the controllers' input lists name ir0…ir7."""
    ir_range: float = 2.0
    """Length of each IR ray, measured from the robot's surface (paper)."""
    camera_range: float = 8.0
    """Omni-camera range from the robot's centre (paper)."""
    robot_count_scale: float = 5.0
    """Counts enter the network squashed: n_resources = tanh(count), n_packages = tanh(count),
    n_robots = tanh(count / this) (chosen, SPEC v2): one object coming into view moves an input by 0.76,
    where v1's min(count, 10)/10 moved it by 0.1, too little for a random arbitrator to notice."""
    nest_center: tuple[float, float] = (5.0, 20.0)
    """The point the nest bearing aims at."""

    # --- gripper ----------------------------------------------------------------------------------------
    grip_distance: float = 0.5
    """A resource is gripped when its centre is this close to the robot's centre (chosen)."""
    grip_half_angle: float = math.pi / 4
    """… and within this angle of the heading (chosen)."""
    hold_offset: float = 0.4
    """A held resource rides this far ahead of the robot's centre (chosen)."""

    # --- resources and packages -------------------------------------------------------------------------
    n_resources: int = 10
    """Single resources at start (paper)."""
    resource_radius: float = 0.15
    resource_mass: float = 0.2
    resource_ground_force: float = 0.6
    """Linear ground friction of a single resource: one robot pushes one easily (chosen)."""
    resource_ground_torque: float = 0.02
    n_packages: int = 5
    """Resource packages at start (paper)."""
    resources_per_package: int = 7
    """Single resources a package breaks into (paper)."""
    package_side: float = 1.6
    package_mass: float = 20.0
    package_ground_force: float = 35.0
    """Linear ground friction of a package: above one robot's drive force, below two (chosen)."""
    package_ground_torque: float = 20.0
    """Rotational ground friction of a package (chosen)."""
    unpack_ring_radius: float = 0.5
    """The resources of an unpacked package appear on a circle of this radius (chosen)."""

    # --- placement (chosen) -----------------------------------------------------------------------------
    resource_x: tuple[float, float] = (12.0, 58.0)
    resource_y: tuple[float, float] = (1.0, 39.0)
    package_x: tuple[float, float] = (14.0, 56.0)
    package_y: tuple[float, float] = (3.0, 37.0)
    package_area_clearance: float = 2.0
    """A package's bounding circle stays this far outside the decomposition area's edge."""
    object_gap: float = 1.0
    """Minimum gap between the bounding circles of any two field objects."""
    package_gap: float = 3.0
    """Minimum gap between the bounding circles of two packages."""
    robot_gap: float = 0.05
    """Minimum gap between two robots placed in the nest."""
    placement_attempts: int = 20000
    """Rejection-sampling budget for one layout; exceeding it means the counts do not fit."""

    # --- conditions for analysis and for worlds beyond the paper (SPEC §10), off by default -------------
    failures: int = 0
    """Robots that fail for good from step ``failure_step`` on: both wheels at 0, the gripper off (so they
    drop what they hold); they stay in the world as obstacles and in N."""
    failure_step: int = 0
    """The first step (0-based) on which the failed robots no longer move."""
    failures_first: bool = False
    """True: robots 0 … k−1 fail; False: k robots drawn by the episode's failure stream."""
    sensor_noise: float = 0.0
    """σ of the Gaussian noise added to each normalised IR and camera input (distances, bearings/π, counts),
    then clipped to the input's range; the gripper state and the global bearings stay exact."""
    actuator_noise: float = 0.0
    """σ of the relative noise on each commanded wheel speed: × (1 + N(0, σ²)), then clipped to ±max."""

    # --- coverage (SPEC §5) -----------------------------------------------------------------------------
    coverage_samples: int = 100
    """Points drawn in the resource field every step for P_s (paper)."""

    # --- solver and contact (part of the results, so frozen here) ----------------------------------------
    solver_iterations: int = 10
    collision_slop: float = 0.005
    robot_friction: float = 0.5
    resource_friction: float = 0.3
    package_friction: float = 0.5
    wall_friction: float = 0.5
    bollard_friction: float = 0.0
    """Frictionless, so a robot that grazes a bollard slides past instead of sticking."""

    def __post_init__(self) -> None:
        _validate(self)

    # Derived quantities, kept as properties so they can never disagree with the fields.
    @property
    def gap_between_bollards(self) -> float:
        return self.bollard_spacing - 2 * self.bollard_radius

    @property
    def package_bound(self) -> float:
        """Radius of a package's bounding circle (half its diagonal)."""
        return self.package_side * math.sqrt(0.5)

    @property
    def max_resources(self) -> int:
        """Resource slots an episode can ever need: the singles plus those born from packages."""
        return self.n_resources + self.n_packages * self.resources_per_package

    @property
    def bollard_ys(self) -> tuple[float, ...]:
        n = int(math.floor(self.arena_height / self.bollard_spacing + 1e-9))
        return tuple(self.bollard_spacing * (k + 0.5) for k in range(n))


def _validate(c: WorldConfig) -> None:
    def positive(name: str) -> None:
        value = getattr(c, name)
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise ConfigError(name, f"must be a positive finite number, got {value!r}")

    def non_negative_int(name: str) -> None:
        value = getattr(c, name)
        if not isinstance(value, int) or isinstance(value, bool) or value < 0:
            raise ConfigError(name, f"must be a non-negative integer, got {value!r}")

    for f in fields(c):
        value = getattr(c, f.name)
        if isinstance(value, float) and not math.isfinite(value):
            raise ConfigError(f.name, f"must be finite, got {value!r}")
    for name in (
        "n_robots",
        "n_resources",
        "n_packages",
        "resources_per_package",
        "failures",
        "failure_step",
        "coverage_samples",
        "placement_attempts",
        "solver_iterations",
        "ir_count",
    ):
        non_negative_int(name)
    for name in (
        "dt",
        "arena_width",
        "arena_height",
        "wall_thickness",
        "nest_width",
        "bollard_radius",
        "bollard_spacing",
        "decomp_radius",
        "robot_radius",
        "robot_mass",
        "wheel_base",
        "max_wheel_speed",
        "drive_force",
        "drive_torque",
        "ir_range",
        "camera_range",
        "robot_count_scale",
        "grip_distance",
        "grip_half_angle",
        "resource_radius",
        "resource_mass",
        "resource_ground_force",
        "resource_ground_torque",
        "package_side",
        "package_mass",
        "package_ground_force",
        "package_ground_torque",
        "collision_slop",
    ):
        positive(name)
    for name in ("n_robots", "ir_count", "solver_iterations", "placement_attempts"):
        if getattr(c, name) < 1:
            raise ConfigError(name, f"must be at least 1, got {getattr(c, name)}")
    for name in (
        "robot_friction",
        "resource_friction",
        "package_friction",
        "wall_friction",
        "bollard_friction",
        "object_gap",
        "package_gap",
        "robot_gap",
        "package_area_clearance",
        "unpack_ring_radius",
        "hold_offset",
    ):
        value = getattr(c, name)
        if not (isinstance(value, (int, float)) and value >= 0):
            raise ConfigError(name, f"must be a non-negative number, got {value!r}")

    if not isinstance(c.failures_first, bool):
        raise ConfigError("failures_first", f"must be true or false, got {c.failures_first!r}")
    for name in ("sensor_noise", "actuator_noise"):
        value = getattr(c, name)
        if isinstance(value, bool) or not (isinstance(value, (int, float)) and 0 <= value <= MAX_NOISE):
            raise ConfigError(name, f"must be a σ in [0, {MAX_NOISE}], got {value!r}")
    if c.failures > c.n_robots:
        raise ConfigError("failures", f"{c.failures} robots cannot fail in a swarm of {c.n_robots}")

    if c.ir_count != ob.N_IR:
        raise ConfigError(
            "ir_count",
            f"the observation and the controllers' inputs have {ob.N_IR} IR rays (SPEC §3), got {c.ir_count}",
        )
    if c.nest_width >= c.arena_width:
        raise ConfigError("nest_width", f"{c.nest_width} leaves no resource field in an arena {c.arena_width} wide")
    gap = c.gap_between_bollards
    if gap <= 2 * c.resource_radius or gap <= 2 * c.robot_radius:
        raise ConfigError(
            "bollard_spacing",
            f"the gap between bollards ({gap:.3f} m) must let a robot "
            f"(⌀ {2 * c.robot_radius}) and a resource (⌀ {2 * c.resource_radius}) through",
        )
    if gap >= c.package_side:
        raise ConfigError(
            "package_side", f"a package of side {c.package_side} fits through the nest entrance gap of {gap:.3f} m"
        )
    if c.hold_offset <= c.robot_radius:
        raise ConfigError("hold_offset", "a held resource must ride outside the robot's body")
    if c.drive_force >= c.package_ground_force:
        raise ConfigError(
            "drive_force",
            f"{c.drive_force} N lets one robot move a package whose "
            f"friction is {c.package_ground_force} N; cooperation would not be required",
        )
    if 2 * c.drive_force <= c.package_ground_force:
        raise ConfigError(
            "package_ground_force",
            f"{c.package_ground_force} N cannot be overcome by two robots of {c.drive_force} N each",
        )

    cx, cy = c.decomp_center
    if not (
        c.nest_width + c.decomp_radius <= cx <= c.arena_width - c.decomp_radius
        and c.decomp_radius <= cy <= c.arena_height - c.decomp_radius
    ):
        raise ConfigError(
            "decomp_center", f"{c.decomp_center} with radius {c.decomp_radius} does not lie inside the resource field"
        )
    nx, ny = c.nest_center
    if not (0 < nx < c.nest_width and 0 < ny < c.arena_height):
        raise ConfigError("nest_center", f"{c.nest_center} is not inside the nest")

    for name, lo_bound, hi_bound, margin in (
        ("resource_x", c.nest_width, c.arena_width, c.resource_radius),
        ("resource_y", 0.0, c.arena_height, c.resource_radius),
        ("package_x", c.nest_width, c.arena_width, c.package_bound),
        ("package_y", 0.0, c.arena_height, c.package_bound),
    ):
        lo, hi = getattr(c, name)
        if not (lo_bound + margin <= lo < hi <= hi_bound - margin):
            raise ConfigError(
                name,
                f"range {lo}–{hi} must lie inside {lo_bound + margin:.3f}–"
                f"{hi_bound - margin:.3f} so the object stays in the field",
            )

    nest_area = (c.nest_width - 2 * c.robot_radius) * (c.arena_height - 2 * c.robot_radius)
    robot_footprint = math.pi * (c.robot_radius + c.robot_gap / 2) ** 2
    if c.n_robots * robot_footprint > 0.5 * nest_area:
        raise ConfigError(
            "n_robots", f"{c.n_robots} robots cannot be placed without overlap in a nest of {nest_area:.0f} m²"
        )


def replace_config(config: WorldConfig, **changes: object) -> WorldConfig:
    """A copy of ``config`` with ``changes``; unknown names raise a ConfigError naming them."""
    known = {f.name for f in fields(WorldConfig)}
    for name in changes:
        if name not in known:
            raise ConfigError(name, "is not a WorldConfig field")
    from dataclasses import replace

    return replace(config, **changes)
