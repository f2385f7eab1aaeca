"""The packed form of a scene: the obstacles as per-family arrays, what distance kernels read.

:class:`~elastic.scene.Scene` builds it once per snapshot (:attr:`Scene.packed`) from its validated
obstacles; :class:`~elastic.clearance.ClearanceKernel` reads nothing else. Obstacles keep their
index in ``Scene.obstacles``: the circle family's columns are ``circle_index``, the polygons'
``polygon_index``, so a kernel scatters each family's distances into ``(..., M)``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray


class PackedScene(NamedTuple):
    """A scene's obstacles as read-only arrays, circles and convex polygons apart.

    ``M`` obstacles: ``Mc`` circles and ``Mp`` polygons, ``V`` the most vertices of any polygon.
    Lengths in the scene's units, velocities in length units / s.

    Attributes:
        circle_index: ``(Mc,)`` int, each circle's index in ``Scene.obstacles``, ascending.
        circle_center: ``(Mc, 2)`` centres.
        circle_radius: ``(Mc,)`` radii (> 0).
        circle_velocity: ``(Mc, 2)`` constant velocities (prediction: ``c + v dt``).
        polygon_index: ``(Mp,)`` int, each polygon's index in ``Scene.obstacles``, ascending.
        polygon_vertices: ``(Mp, V, 2)`` counter-clockwise vertices; a polygon with fewer than V
            vertices is padded by repeating its vertex 0 (zero-length edges, which the distance
            functions ignore).
        polygon_velocity: ``(Mp, 2)`` constant velocities.
        polygon_center: ``(Mp, 2)`` each polygon's vertex centroid, the centre of its bounding
            disc.
        polygon_radius: ``(Mp,)`` the bounding disc's radius: the largest distance from the
            centroid to a vertex, so the disc contains the polygon (its distance is a lower bound
            of the polygon's).
        size: ``M``, the number of obstacles.
    """

    circle_index: NDArray
    circle_center: NDArray
    circle_radius: NDArray
    circle_velocity: NDArray
    polygon_index: NDArray
    polygon_vertices: NDArray
    polygon_velocity: NDArray
    polygon_center: NDArray
    polygon_radius: NDArray
    size: int


def read_only(values: ArrayLike, dtype: type = float) -> NDArray:
    """``values`` as a new read-only array of ``dtype``."""
    arr: NDArray = np.array(values, dtype=dtype)
    arr.setflags(write=False)
    return arr
