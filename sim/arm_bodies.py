"""The arm's links in the pymunk world: one kinematic body per link, posed before every step.

Link ``i`` is a ``Segment`` from its body's origin (joint ``i``) along the body's x axis, of
length ``l_i`` and radius ``r_i = max(arm.link_radii[i], min_link_radius)`` (each link at its own
radius). Posing the arm at ``q`` towards ``q_end`` over ``dt`` puts body ``i`` at joint ``i``,
``p_i(q) = sum_{j < i} l_j (cos theta_j, sin theta_j)`` with ``theta_j = q_0 + ... + q_j``, at
angle ``theta_i(q)``, with the constant velocities that carry it to its pose at ``q_end``:
``v_i = (p_i(q_end) - p_i(q)) / dt`` and ``omega_i = (theta_i(q_end) - theta_i(q)) / dt`` (the
joints move along chords).
"""

from __future__ import annotations

import math

import numpy as np
import pymunk
from numpy.typing import NDArray

from elastic.geometry.arm import PlanarArm
from sim.bodies import add_link


class ArmBodies:
    """The arm's link bodies and segments in ``space`` (added now, base link first).

    Args:
        space: the pymunk space.
        arm: the arm (its lengths and per-link radii; its base at the origin).
        min_link_radius: every segment is at least this thick (length units).

    Attributes:
        radii: ``(n,)`` read-only: each segment's radius, ``max(arm.link_radii, min_link_radius)``.
        bodies: the ``n`` kinematic bodies, base link first.
        index: each link's segment shape -> its link index.
    """

    def __init__(self, space: pymunk.Space, arm: PlanarArm, min_link_radius: float) -> None:
        self._lengths = [float(x) for x in arm.lengths]
        self._lengths_array = np.asarray(arm.lengths, dtype=float)
        radii = np.maximum(np.asarray(arm.link_radii, dtype=float), float(min_link_radius))
        radii.flags.writeable = False
        self.radii: NDArray = radii
        self.bodies: list[pymunk.Body] = []
        self.index: dict[pymunk.Shape, int] = {}
        for i, length in enumerate(self._lengths):
            body, seg = add_link(space, length, float(radii[i]))
            self.bodies.append(body)
            self.index[seg] = i

    def pose(self, q: NDArray, q_end: NDArray, dt: float) -> None:
        """Put the link bodies at ``q`` (rad) with velocities that carry them to ``q_end`` in
        ``dt`` (s), as in the module docstring.

        Plain float arithmetic (n is small): this runs every step.
        """
        th0 = th1 = 0.0
        x0 = y0 = x1 = y1 = 0.0
        for i, body in enumerate(self.bodies):
            th0 += float(q[i])
            th1 += float(q_end[i])
            body.position = (x0, y0)
            body.angle = th0
            body.velocity = ((x1 - x0) / dt, (y1 - y0) / dt)
            body.angular_velocity = (th1 - th0) / dt
            length = self._lengths[i]
            x0, y0 = x0 + length * math.cos(th0), y0 + length * math.sin(th0)
            x1, y1 = x1 + length * math.cos(th1), y1 + length * math.sin(th1)

    def reindex(self, space: pymunk.Space) -> None:
        """Update the space's spatial index after a pose without a step (a teleport)."""
        for body in self.bodies:
            space.reindex_shapes_for_body(body)

    def segments(self) -> tuple[NDArray, NDArray]:
        """``(a, b)`` each ``(n, 2)``: the link centrelines as the bodies are now."""
        a = np.array([tuple(body.position) for body in self.bodies]).reshape(-1, 2)
        ang = np.array([body.angle for body in self.bodies])
        b = a + self._lengths_array[:, None] * np.stack((np.cos(ang), np.sin(ang)), axis=-1)
        return a, b
