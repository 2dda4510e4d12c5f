"""Builds a fresh pymunk Space from a WorldConfig and a Layout (SPEC §1–2).

Top-down physics: no gravity. Ground friction ties each movable body to the static body with a pivot
joint and a gear joint whose ``max_bias`` is 0 and ``max_force`` finite (pymunk's examples/tank.py).
Robots are dragged the same way by a kinematic control body whose velocity the controller sets.
"""

from __future__ import annotations

from dataclasses import dataclass

import pymunk

from worker.sim.config import WorldConfig
from worker.sim.layout import Layout

ROBOT, RESOURCE, PACKAGE, WALL, BOLLARD = 1, 2, 3, 4, 5
SOLID = pymunk.ShapeFilter()
GHOST = pymunk.ShapeFilter(categories=0, mask=0)
"""A held resource's filter: it collides with nothing and no query sees it (SPEC §2 gripper)."""


@dataclass
class Movable:
    """A body with its shape and the two ground-friction (or drive) joints that go in and out with it."""

    body: pymunk.Body
    shape: pymunk.Shape
    joints: tuple[pymunk.Constraint, pymunk.Constraint]

    def parts(self) -> tuple:
        return (self.body, self.shape, *self.joints)


@dataclass
class Robot(Movable):
    control: pymunk.Body


def new_space(config: WorldConfig) -> pymunk.Space:
    space = pymunk.Space()
    space.gravity = (0.0, 0.0)
    space.iterations = config.solver_iterations
    space.collision_slop = config.collision_slop
    return space


def add_walls(space: pymunk.Space, config: WorldConfig) -> None:
    """Four thick static boxes whose inner faces are the arena's edges; corners overlap."""
    w, h, t = config.arena_width, config.arena_height, config.wall_thickness
    static = space.static_body
    boxes = [
        [(-t, -t), (w + t, -t), (w + t, 0.0), (-t, 0.0)],
        [(-t, h), (w + t, h), (w + t, h + t), (-t, h + t)],
        [(-t, -t), (0.0, -t), (0.0, h + t), (-t, h + t)],
        [(w, -t), (w + t, -t), (w + t, h + t), (w, h + t)],
    ]
    for verts in boxes:
        shape = pymunk.Poly(static, verts)
        shape.friction = config.wall_friction
        shape.elasticity = 0.0
        shape.collision_type = WALL
        space.add(shape)


def add_bollards(space: pymunk.Space, config: WorldConfig) -> None:
    for y in config.bollard_ys:
        shape = pymunk.Circle(space.static_body, config.bollard_radius, (config.nest_width, y))
        shape.friction = config.bollard_friction
        shape.elasticity = 0.0
        shape.collision_type = BOLLARD
        space.add(shape)


def _ground_joints(static: pymunk.Body, body: pymunk.Body, force: float, torque: float):
    pivot = pymunk.PivotJoint(static, body, (0.0, 0.0), (0.0, 0.0))
    gear = pymunk.GearJoint(static, body, 0.0, 1.0)
    for joint in (pivot, gear):
        joint.max_bias = 0.0
        # With max_bias 0 the bias velocity is clamped to a (signed) zero that does not depend on the
        # error bias, only on the error's sign; 0 spares Chipmunk its pow(error_bias, dt) per joint and step.
        joint.error_bias = 0.0
    pivot.max_force = force
    gear.max_force = torque
    return pivot, gear


def make_robot(space: pymunk.Space, config: WorldConfig, index: int, x: float, y: float, angle: float) -> Robot:
    r = config.robot_radius
    body = pymunk.Body(config.robot_mass, pymunk.moment_for_circle(config.robot_mass, 0.0, r))
    body.position = (x, y)
    body.angle = angle
    shape = pymunk.Circle(body, r)
    shape.friction = config.robot_friction
    shape.elasticity = 0.0
    shape.collision_type = ROBOT
    # A group of its own lets a robot's IR oracle query exclude the robot itself (tests).
    shape.filter = pymunk.ShapeFilter(group=index + 1)
    control = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
    control.position = (x, y)
    control.angle = angle
    drive, steer = _ground_joints(control, body, config.drive_force, config.drive_torque)
    return Robot(body, shape, (drive, steer), control)


def make_resource(space: pymunk.Space, config: WorldConfig, x: float, y: float) -> Movable:
    r = config.resource_radius
    body = pymunk.Body(config.resource_mass, pymunk.moment_for_circle(config.resource_mass, 0.0, r))
    body.position = (x, y)
    shape = pymunk.Circle(body, r)
    shape.friction = config.resource_friction
    shape.elasticity = 0.0
    shape.collision_type = RESOURCE
    joints = _ground_joints(space.static_body, body, config.resource_ground_force, config.resource_ground_torque)
    return Movable(body, shape, joints)


def make_package(space: pymunk.Space, config: WorldConfig, x: float, y: float, angle: float) -> Movable:
    side = config.package_side
    body = pymunk.Body(config.package_mass, pymunk.moment_for_box(config.package_mass, (side, side)))
    body.position = (x, y)
    body.angle = angle
    shape = pymunk.Poly.create_box(body, (side, side))
    shape.friction = config.package_friction
    shape.elasticity = 0.0
    shape.collision_type = PACKAGE
    joints = _ground_joints(space.static_body, body, config.package_ground_force, config.package_ground_torque)
    return Movable(body, shape, joints)


def build(config: WorldConfig, layout: Layout) -> tuple[pymunk.Space, list[Robot], list[Movable], list[Movable]]:
    """A fresh space for one episode; a new one every reset keeps episodes bit-identical per seed."""
    space = new_space(config)
    add_walls(space, config)
    add_bollards(space, config)
    robots = [
        make_robot(space, config, i, x, y, a)
        for i, ((x, y), a) in enumerate(zip(layout.robot_pos.tolist(), layout.robot_angle.tolist()))
    ]
    for robot in robots:
        space.add(robot.control, *robot.parts())
    resources = [make_resource(space, config, x, y) for x, y in layout.resource_pos.tolist()]
    for res in resources:
        space.add(*res.parts())
    packages = [
        make_package(space, config, x, y, a)
        for (x, y), a in zip(layout.package_pos.tolist(), layout.package_angle.tolist())
    ]
    for pkg in packages:
        space.add(*pkg.parts())
    return space, robots, resources, packages
