"""The pymunk bodies of the world: the walled box and the pedestal, the obstacles, the arm's links.

Collision types tell links (:data:`LINK`) from obstacles (:data:`OBSTACLE`); shape filters keep
the links from colliding with each other (one group: they touch at the joints), with the walls and
with the pedestal. Every shape is elastic (elasticity 1) and frictionless.
"""

from __future__ import annotations

import numpy as np
import pymunk

from sim.obstacle_spec import ObstacleSpec

WALL_RADIUS = 0.5  # thickness of the wall segments (length units), outside the box
COLLISION_SLOP = 1e-3  # pymunk's allowed overlap (default 0.1 is large for this scene)
LINK, OBSTACLE = 1, 2  # pymunk collision types
_CAT_ARM, _CAT_OBSTACLE, _CAT_STATIC = 0b001, 0b010, 0b100
_ARM_GROUP = 1  # shapes of one group never collide


def new_space() -> pymunk.Space:
    """An empty space without gravity and with a small collision slop."""
    space = pymunk.Space()
    space.gravity = (0.0, 0.0)
    space.collision_slop = COLLISION_SLOP
    return space


def _elastic(shape: pymunk.Shape) -> None:
    shape.elasticity, shape.friction = 1.0, 0.0


def add_box(space: pymunk.Space, box: float, pedestal_radius: float) -> None:
    """Static walls whose inner faces are the edges of ``[-box, box]^2``, and a static disc of
    ``pedestal_radius`` (none for 0) at the origin. Only obstacles collide with them."""
    sb = space.static_body
    e = box + WALL_RADIUS
    corners = [(-e, -e), (e, -e), (e, e), (-e, e)]
    statics: list[pymunk.Shape] = [
        pymunk.Segment(sb, corners[k], corners[(k + 1) % 4], WALL_RADIUS) for k in range(4)
    ]
    if pedestal_radius > 0:
        statics.append(pymunk.Circle(sb, pedestal_radius))
    for shape in statics:
        _elastic(shape)
        shape.filter = pymunk.ShapeFilter(categories=_CAT_STATIC, mask=_CAT_OBSTACLE)
    space.add(*statics)


def add_obstacle(space: pymunk.Space, s: ObstacleSpec) -> tuple[pymunk.Body, pymunk.Shape]:
    """A dynamic body of unit density and infinite moment of inertia (it only translates), or
    a kinematic one for a scripted obstacle (the world drives it along its script)."""
    if s.local_vertices is None:
        area = np.pi * s.radius**2
    else:
        x, y = s.local_vertices[:, 0], s.local_vertices[:, 1]
        area = 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))
    if s.script is None:
        body = pymunk.Body(float(area), float("inf"))
    else:
        body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
    body.position = (float(s.center[0]), float(s.center[1]))
    body.velocity = (float(s.velocity[0]), float(s.velocity[1]))
    if s.local_vertices is None:
        shape: pymunk.Shape = pymunk.Circle(body, s.radius)
    else:
        verts = [(float(v[0]), float(v[1])) for v in s.local_vertices]
        shape = pymunk.Poly(body, verts, radius=0)
    _elastic(shape)
    shape.collision_type = OBSTACLE
    shape.filter = pymunk.ShapeFilter(categories=_CAT_OBSTACLE)
    space.add(body, shape)
    return body, shape


def add_link(space: pymunk.Space, length: float, radius: float) -> tuple[pymunk.Body, pymunk.Shape]:
    """A kinematic body with a ``Segment`` from its origin along its x axis; it collides only
    with obstacles."""
    body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
    seg = pymunk.Segment(body, (0.0, 0.0), (float(length), 0.0), radius)
    _elastic(seg)
    seg.collision_type = LINK
    seg.filter = pymunk.ShapeFilter(group=_ARM_GROUP, categories=_CAT_ARM, mask=_CAT_OBSTACLE)
    space.add(body, seg)
    return body, seg
