"""The foraging world (SPEC §1–2, §5) as a reset/step object.

``reset(seed)`` builds a fresh pymunk space from a layout drawn through ``SeedSequence``; ``step`` applies
one control step (wheel speeds, gripper, the subtask label used for accounting), advances the physics by
``dt`` and returns the observation matrix. A step is one compiled call (``kernels.step``) over one struct
of the world's arrays (``world_arrays``): gripper and drive, the bulk body writes, Chipmunk's step, the
contacts, the bulk body reads (``batch_io``), events, coverage and sensors; a grip swaps the resource's
shape filter through Chipmunk's setter in the same call (``kernels.apply_grip``). Python only makes or
removes pymunk bodies when a resource is collected or a package unpacked.
"""

from __future__ import annotations

import numpy as np
import pymunk

from worker import portable_math
from worker.seeding import (
    ACTUATOR_NOISE_STREAM,
    COVERAGE_STREAM,
    FAILURE_STREAM,
    LAYOUT_STREAM,
    SENSOR_NOISE_STREAM,
    generator,
)
from worker.sim import kernels, space_builder
from worker.sim import observation as ob
from worker.sim.batch_io import BodyIO
from worker.sim.config import WorldConfig
from worker.sim.layout import Layout, sample_layout
from worker.sim.metrics import EpisodeResult
from worker.sim.native import address, shape_filter_words
from worker.sim.sensors import geometry_vector, step_scratch
from worker.sim.world_arrays import new_world_arrays

_SAMPLE_CHUNK = 256  # coverage samples are drawn this many steps at a time


def _scalars(c: WorldConfig) -> np.ndarray:
    k = np.zeros(kernels.N_SCALARS)
    k[kernels.K_GRIP_D] = c.grip_distance
    k[kernels.K_GRIP_HALF] = c.grip_half_angle
    k[kernels.K_HOLD] = c.hold_offset
    k[kernels.K_VMAX] = c.max_wheel_speed
    k[kernels.K_WHEEL_BASE] = c.wheel_base
    k[kernels.K_NEST_X] = c.nest_width
    k[kernels.K_DEC_X], k[kernels.K_DEC_Y] = c.decomp_center
    k[kernels.K_DEC_R] = c.decomp_radius
    k[kernels.K_RING_R] = c.unpack_ring_radius
    k[kernels.K_PER_PACKAGE] = c.resources_per_package
    k[kernels.K_N_RES0] = c.n_resources
    k[kernels.K_CAM] = c.camera_range
    return k


class World:
    """One arena with its swarm. Not thread-safe; one episode at a time."""

    def __init__(self, config: WorldConfig | None = None) -> None:
        self.config = config if config is not None else WorldConfig()
        c = self.config
        n, r, p = c.n_robots, c.max_resources, c.n_packages
        self._geo = geometry_vector(c)
        self._k = _scalars(c)
        self._bollard_y = np.array(c.bollard_ys, dtype=np.float64)
        self._grip_filters = np.array(
            shape_filter_words(space_builder.GHOST) + shape_filter_words(space_builder.SOLID), dtype=np.int64
        )
        self.obs = np.zeros((n, ob.N_OBS))
        self.robot_pos = np.zeros((n, 2))
        self.robot_angle = np.zeros(n)
        self.holding = np.full(n, -1, dtype=np.int64)
        self.res_pos = np.zeros((r, 2))
        self.res_state = np.zeros(r, dtype=np.int8)
        self.pkg_pos = np.zeros((p, 2))
        self.pkg_angle = np.zeros(p)
        self.pkg_alive = np.zeros(p, dtype=np.bool_)
        self._res_e0 = np.zeros(r)
        self._pkg_d0 = np.zeros(p)
        self._taken = np.empty(n, dtype=np.int64)
        self._dropped = np.empty(n, dtype=np.int64)
        self._collected = np.empty(r, dtype=np.int64)
        self._unpacked = np.empty(max(p, 1), dtype=np.int64)
        self._subtask_steps = np.zeros(4, dtype=np.int64)  # the three subtasks, then 'single network'
        self._totals = np.zeros(kernels.N_TOTALS, dtype=np.int64)
        self._events = np.zeros(kernels.N_EVENTS, dtype=np.int64)
        self._samples = np.zeros((_SAMPLE_CHUNK, c.coverage_samples, 2))
        self._idle = np.zeros(n, dtype=np.int64)
        self._scratch = step_scratch(c)
        self._action_buffers = (np.zeros((n, 2)), np.zeros(n, dtype=np.bool_), np.zeros(n, dtype=np.int64))
        # SPEC §10's conditions: the failed robots, and a chunk of σ-scaled noise rows beside the coverage
        # samples' (none while that noise is off, which the kernels read as off)
        self._failed = np.zeros(n, dtype=np.bool_)
        self._obs_noise = np.zeros((_SAMPLE_CHUNK if c.sensor_noise > 0 else 0, n, len(kernels.NOISY_COLUMNS)))
        self._wheel_noise = np.zeros((_SAMPLE_CHUNK if c.actuator_noise > 0 else 0, n, 2))
        self.fused = True
        """False: the step's parts are called one by one, with pymunk's own ``Space.step`` (``bench sim``)."""
        self.space: pymunk.Space | None = None
        self.layout: Layout | None = None
        self.step_count = 0

    # ------------------------------------------------------------------------------------------------
    def reset(self, seed: int, layout: Layout | None = None) -> np.ndarray:
        """Start an episode from the layout of ``seed`` (or the one given); returns the first observation.

        ``seed`` also seeds the coverage samples, so an explicit layout still gives a reproducible episode.
        """
        c = self.config
        self.layout = layout if layout is not None else sample_layout(c, generator(seed, LAYOUT_STREAM))
        self._coverage_rng = generator(seed, COVERAGE_STREAM)
        self._sensor_rng = generator(seed, SENSOR_NOISE_STREAM) if len(self._obs_noise) else None
        self._actuator_rng = generator(seed, ACTUATOR_NOISE_STREAM) if len(self._wheel_noise) else None
        self._failures_due = c.failures > 0
        self._failed[:] = False
        self._failing = self._failing_robots(seed)
        space, self._robots, resources, self._packages = space_builder.build(c, self.layout)
        self.space = space
        self._resources: list[space_builder.Movable | None] = list(resources)
        self._resources += [None] * (c.max_resources - len(resources))
        n = c.n_robots
        self._slot_of_body: dict[int, int] = {}
        for i, robot in enumerate(self._robots):
            self._slot_of_body[robot.body.id] = i
            self._slot_of_body[robot.control.id] = n + i
        for s, res in enumerate(resources):
            self._slot_of_body[res.body.id] = 2 * n + s
        for j, pkg in enumerate(self._packages):
            self._slot_of_body[pkg.body.id] = 2 * n + c.max_resources + j
        self._robot_ids = np.sort(np.array([r.body.id for r in self._robots], dtype=np.int64))

        self.holding[:] = -1
        self.res_state[:] = ob.UNBORN
        self.res_state[: c.n_resources] = ob.FREE
        self.res_pos[:] = 0.0
        self.res_pos[: c.n_resources] = self.layout.resource_pos
        self._res_e0[:] = 0.0
        self._res_e0[: c.n_resources] = np.maximum(0.0, self.layout.resource_pos[:, 0] - c.nest_width)
        self.pkg_alive[:] = True
        self.pkg_pos[:] = self.layout.package_pos
        self.pkg_angle[:] = self.layout.package_angle
        self._pkg_d0[:] = self._area_distance(self.pkg_pos)
        self.robot_pos[:] = self.layout.robot_pos
        self.robot_angle[:] = self.layout.robot_angle
        self._subtask_steps[:] = 0
        self.step_count = 0
        self.resources_collected = 0
        self.packages_unpacked = 0
        self._totals[:] = 0
        self._last_unpack_step = -1
        self._no_resource_step = -1
        self._samples_start, self._samples_end = 0, -1
        self._remap()
        self._draw_samples()
        kernels.read_poses(self._arrays)
        if kernels.account(self._arrays, self._idle, self._samples, 0, 0, False) == kernels.BODIES:
            self._apply_events()
        self._subtask_steps[:] = 0  # the reset's own pass is no step
        return self.obs

    def step(self, wheels: np.ndarray, gripper: np.ndarray, subtask: np.ndarray) -> np.ndarray:
        """One control step: ``wheels`` (n×2, m/s), ``gripper`` (n, bool), ``subtask`` (n, int labels)."""
        row = self._next_row()
        st = self._arrays
        if not self.fused:
            what = self._step_in_parts(wheels, gripper, subtask, row)
        else:
            what = kernels.step(st, wheels, gripper, subtask, self._samples, row, self.config.dt)
        return self._end_step(what)

    def step_actions(self, actions: np.ndarray, subtask: np.ndarray, rewards: np.ndarray) -> np.ndarray:
        """``step`` from ``actions``, an (n, 3) C-ordered float matrix of (left, right, gripper) rows with the
        gripper on above 0 (the env's action); ``rewards`` (n,) receives each robot's part of ΣD_ir over the
        step: how much nearer to the nest the resource it held at the start came."""
        n = self.config.n_robots
        if (
            actions.shape != (n, 3)
            or actions.dtype != np.float64
            or not actions.flags.c_contiguous
            or rewards.shape != (n,)
        ):  # compiled code checks no bounds
            raise ValueError(
                f"actions must be a C-ordered float64 ({n}, 3) matrix and rewards ({n},), "
                f"got {actions.dtype} {actions.shape} and {rewards.shape}"
            )
        wheels, gripper, carried = self._action_buffers
        if not self.fused:
            kernels.read_actions(self._arrays, actions, wheels, gripper, carried, rewards)
            self.step(wheels, gripper, subtask)
            kernels.finish_rewards(self._arrays, carried, rewards)
            return self.obs
        row = self._next_row()
        st = self._arrays
        what = kernels.step_actions(
            st, actions, wheels, gripper, subtask, self._samples, row, self.config.dt, carried, rewards
        )
        return self._end_step(what)

    def _end_step(self, what: int) -> np.ndarray:
        self.step_count += 1
        if what == kernels.BODIES:
            self._apply_events()
        return self.obs

    def run_loop(self, loop, arrays, steps: int) -> np.ndarray:
        """``steps`` steps under a compiled loop of many steps, ``loop(st, arrays, samples, row, steps, dt)
        -> (steps done, QUIET | BODIES)``, as ``worker.episode_loop.run_steps`` (a controller's program and
        the step): the world knows no controller. The loop stops after a step whose bodies Python must make
        or remove, and at the end of the coverage samples' row; the caller checks ``arrays`` fit."""
        dt = self.config.dt
        st = self._arrays
        left = steps
        while left > 0:
            row = self._next_row()
            chunk = min(left, self._steps_in_row())
            done, what = loop(st, arrays, self._samples, row, chunk, dt)
            self.step_count += done
            left -= done
            if what == kernels.BODIES:
                self._apply_events()
                st = self._arrays  # made anew when bodies entered or left
        return self.obs

    def _step_in_parts(self, wheels: np.ndarray, gripper: np.ndarray, subtask: np.ndarray, row: int) -> int:
        """The same step as ``kernels.step``, a kernel per part and pymunk's own ``Space.step``, for timing."""
        st = self._arrays
        if kernels.drive(st, wheels, gripper, row):
            kernels.apply_grip(st)
        kernels.write_controls(st)
        self.space.step(self.config.dt)
        collisions = kernels.contacts_begun(st)
        kernels.read_poses(st)
        return kernels.account(st, subtask, self._samples, row, collisions, True)

    def result(self) -> EpisodeResult:
        """Metrics of the episode so far, with M = the steps taken (SPEC §5)."""
        c = self.config
        m = self.step_count
        e_end = np.maximum(0.0, self.res_pos[:, 0] - c.nest_width)
        born = self.res_state != ob.UNBORN
        e_end[self.res_state == ob.COLLECTED] = 0.0
        d_end = self._area_distance(self.pkg_pos)
        d_end[~self.pkg_alive] = 0.0
        all_unpacked = c.n_packages > 0 and self.packages_unpacked == c.n_packages
        return EpisodeResult(
            steps=m,
            resources_collected=self.resources_collected,
            packages_unpacked=self.packages_unpacked,
            coverage=int(self._totals[kernels.T_COVERED]) / m if m else 0.0,
            collisions=int(self._totals[kernels.T_COLLISIONS]),
            sum_d_ir=float(np.sum((self._res_e0 - e_end)[born])),
            sum_d_rp=float(np.sum(self._pkg_d0 - d_end)),
            r_decomposition=m - self._last_unpack_step if all_unpacked else 0,
            r_transportation=m - self._no_resource_step if self._no_resource_step >= 0 else 0,
            steps_exploration=int(self._subtask_steps[ob.EXPLORATION]),
            steps_decomposition=int(self._subtask_steps[ob.DECOMPOSITION]),
            steps_transportation=int(self._subtask_steps[ob.TRANSPORTATION]),
        )

    # ------------------------------------------------------------------------------------------------
    def _area_distance(self, pos: np.ndarray) -> np.ndarray:
        c = self.config
        centre = np.asarray(c.decomp_center)
        return np.maximum(0.0, portable_math.hypot(*(pos - centre).T) - c.decomp_radius)

    def _next_row(self) -> int:
        """The row of ``_samples`` that the next step's coverage uses, drawing the next chunk when it is due;
        the chunk's rows last until ``_samples_end``. The robots due to fail stop from this step on."""
        if self.step_count >= self._samples_end:
            self._draw_samples()
        if self._failures_due and self.step_count >= self.config.failure_step:
            self._failed[self._failing] = True
            self._failures_due = False
        return self.step_count + 1 - self._samples_start

    def _steps_in_row(self) -> int:
        """Steps from now that the current chunk of rows covers, and no further than a failure due."""
        end = self._samples_end
        if self._failures_due:
            end = min(end, max(self.config.failure_step, self.step_count + 1))
        return end - self.step_count

    def _failing_robots(self, seed: int) -> np.ndarray:
        """The robots SPEC §10's failure condition stops: the first k, or k drawn by the failure stream."""
        c = self.config
        if c.failures_first or c.failures == 0:
            return np.arange(c.failures)
        return np.sort(generator(seed, FAILURE_STREAM).choice(c.n_robots, size=c.failures, replace=False))

    def _draw_samples(self) -> None:
        """The coverage samples of the next ``_SAMPLE_CHUNK`` steps, from the step after ``step_count`` on
        (the reset's own pass uses the first row), into the same array, which the kernels keep."""
        c = self.config
        u = self._coverage_rng.random(out=self._samples)
        u[..., 0] = c.nest_width + u[..., 0] * (c.arena_width - c.nest_width)
        u[..., 1] *= c.arena_height
        self._samples_start = self.step_count + 1 if self._samples_end >= 0 else 0
        self._samples_end = self._samples_start + _SAMPLE_CHUNK - 1
        for rng, rows, sigma in (
            (self._sensor_rng, self._obs_noise, c.sensor_noise),
            (self._actuator_rng, self._wheel_noise, c.actuator_noise),
        ):
            if len(rows):
                rng.standard_normal(out=rows)
                rows *= sigma

    def _remap(self) -> None:
        """Rebuild the bodies' addresses and the struct after bodies entered or left the space."""
        # the struct borrows every array it is given: these are kept here for as long as it lives
        self._robot_bodies = self._addresses(self._robots)
        self._res_bodies = self._addresses(self._resources)
        self._res_shapes = self._addresses(self._resources, shapes=True)
        self._pkg_bodies = self._addresses(self._packages)
        self._io = io = BodyIO(self.space, [robot.control for robot in self._robots])
        self._arrays = new_world_arrays(
            self.robot_pos,
            self.robot_angle,
            self.holding,
            self.res_pos,
            self.res_state,
            self._res_e0,
            self.pkg_pos,
            self.pkg_angle,
            self.pkg_alive,
            self._subtask_steps,
            self.obs,
            self._k,
            self._geo,
            self._bollard_y,
            self._robot_ids,
            self._taken,
            self._dropped,
            self._collected,
            self._unpacked,
            self._totals,
            self._events,
            io.velocities,
            io.control_addresses,
            self._robot_bodies,
            self._res_bodies,
            self._res_shapes,
            self._pkg_bodies,
            self._grip_filters,
            io.native,
            io.arbiter_header,
            io.arbiter_words,
            self._failed,
            self._obs_noise,
            self._wheel_noise,
            self._scratch,
        )

    def _addresses(self, movables: list, shapes: bool = False) -> np.ndarray:
        """The address of each slot's body (or shape) while it is in the space, else 0."""
        return np.array(
            [
                address(m.shape._shape if shapes else m.body._body)
                if m is not None and m.body.id in self._slot_of_body
                else 0
                for m in movables
            ],
            dtype=np.int64,
        )

    def _apply_events(self) -> None:
        c = self.config
        n_held, n_free, n_unpack = (int(v) for v in self._events[kernels.E_HELD : kernels.E_UNPACKED + 1])
        n = c.n_robots
        for s in self._collected[:n_free].tolist():
            res = self._resources[s]
            self.space.remove(*res.parts())
            del self._slot_of_body[res.body.id]
        self.resources_collected += n_held + n_free
        for j in self._unpacked[:n_unpack].tolist():
            pkg = self._packages[j]
            self.space.remove(*pkg.parts())
            del self._slot_of_body[pkg.body.id]
            base = c.n_resources + j * c.resources_per_package
            for s in range(base, base + c.resources_per_package):
                x, y = self.res_pos[s].tolist()  # placed on the ring by the kernel
                res = space_builder.make_resource(self.space, c, x, y)
                self.space.add(*res.parts())
                self._resources[s] = res
                self._slot_of_body[res.body.id] = 2 * n + s
            self.packages_unpacked += 1
        if n_unpack and self.packages_unpacked == c.n_packages:
            self._last_unpack_step = self.step_count
        if self._no_resource_step < 0 and not np.any((self.res_state == ob.FREE) | (self.res_state == ob.HELD)):
            self._no_resource_step = self.step_count
        if n_free or n_unpack:
            self._remap()
