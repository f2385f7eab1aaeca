"""Contacts between the arm's links and the obstacles, as the pymunk world logs them.

A pymunk ``begin`` callback on the (link, obstacle) collision types records a :class:`Contact`
each time a link's segment (at its own radius) starts touching an obstacle's shape.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pymunk
from numpy.typing import NDArray


class Contact(NamedTuple):
    """A link started touching an obstacle.

    Attributes:
        time: world time (s) at the end of the substep in which the touch began.
        link: link index (0 = the link at the base).
        obstacle: obstacle index (the order of :meth:`sim.world.World.snapshot`).
        point: ``(2,)`` contact point (midpoint of pymunk's two surface points).
        depth: penetration depth at the first contact point (>= 0, length units).
    """

    time: float
    link: int
    obstacle: int
    point: NDArray
    depth: float


class ContactLog:
    """Every contact so far, filled by :meth:`begin` (pymunk's ``begin`` callback).

    Args:
        links: each link's shape -> its link index.
        obstacles: each obstacle's shape -> its obstacle index.

    Attributes:
        contacts: the contacts, in the order they began.
        time: world time (s) at the end of the substep being stepped (set by the world).
    """

    def __init__(self, links: dict[pymunk.Shape, int], obstacles: dict[pymunk.Shape, int]) -> None:
        self._links = links
        self._obstacles = obstacles
        self.contacts: list[Contact] = []
        self.time = 0.0

    def begin(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: object) -> None:
        """Record the touch of ``arbiter``'s link and obstacle at :attr:`time`; its point and
        depth from pymunk's first contact point (NaN point, depth 0 without one)."""
        a, b = arbiter.shapes
        link = self._links.get(a, self._links.get(b))
        obstacle = self._obstacles.get(a, self._obstacles.get(b))
        assert link is not None and obstacle is not None
        points = arbiter.contact_point_set.points
        if points:
            p = points[0]
            point = 0.5 * np.array([p.point_a.x + p.point_b.x, p.point_a.y + p.point_b.y])
            depth = max(0.0, -float(p.distance))
        else:
            point, depth = np.full(2, np.nan), 0.0
        self.contacts.append(Contact(self.time, link, obstacle, point, depth))
