"""The packed form of a scene: the obstacles as per-family arrays, what distance kernels read.

:class:`~elastic.geometry.scene.Scene` builds it once per snapshot (:attr:`Scene.packed`) from its
validated
obstacles; :class:`~elastic.geometry.clearance.ClearanceKernel` reads nothing else. Obstacles keep
their
index in ``Scene.obstacles``: the circle family's columns are ``circle_index``, the polygons'
``polygon_index``, so a kernel scatters each family's distances into ``(..., M)``.

Prediction reads the path tables (:mod:`elastic.geometry.paths`): each obstacle's displacement
``dt``
seconds after the snapshot is ``d_k + w_k (dt - t_k)`` of its knot table; an obstacle at constant
velocity has the one-knot table ``(0, 0, v)``, and with no path in the scene every table has one
knot (``K = 1``) and :meth:`PackedScene.circle_shift` is ``dt v`` exactly as before paths.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from elastic.geometry.paths import displacement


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
        circle_path_time: ``(Mc, K)`` knot times ``t_k`` (s) of each circle's path table, from
            ``t_0 = 0``; shorter tables padded by repeating their last knot.
        circle_path_offset: ``(Mc, K, 2)`` displacements ``d_k`` at the knots.
        circle_path_rate: ``(Mc, K, 2)`` velocities ``w_k`` from knot k on.
        polygon_path_time, polygon_path_offset, polygon_path_rate: the same for the polygons
            (their vertices translate by the displacement).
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
    circle_path_time: NDArray
    circle_path_offset: NDArray
    circle_path_rate: NDArray
    polygon_path_time: NDArray
    polygon_path_offset: NDArray
    polygon_path_rate: NDArray
    size: int

    @property
    def has_paths(self) -> bool:
        """True when some obstacle follows a path (the tables have more than one knot)."""
        return self.circle_path_time.shape[1] > 1 or self.polygon_path_time.shape[1] > 1

    def circle_shift(self, dt: ArrayLike, which: NDArray | None = None) -> NDArray:
        """``(..., Mc, 2)`` the circles' displacements ``dt`` seconds after the snapshot.

        ``dt`` broadcastable to ``(Mc,)`` (or to ``which``'s shape: then only the circles
        ``which``, an index array, each at its own ``dt``).
        """
        return _shift(self.circle_path_time, self.circle_path_offset, self.circle_path_rate,
                      dt, which)  # fmt: skip

    def polygon_shift(self, dt: ArrayLike, which: NDArray | None = None) -> NDArray:
        """``(..., Mp, 2)`` the polygons' translations ``dt`` seconds after the snapshot
        (``which`` as in :meth:`circle_shift`)."""
        return _shift(self.polygon_path_time, self.polygon_path_offset, self.polygon_path_rate,
                      dt, which)  # fmt: skip


def _shift(
    times: NDArray, offsets: NDArray, rates: NDArray, dt: ArrayLike, which: NDArray | None
) -> NDArray:
    """:func:`~elastic.geometry.paths.displacement` of one family's tables; ``dt v``
    without paths."""
    if which is not None:
        times, offsets, rates = times[which], offsets[which], rates[which]
    t = np.asarray(dt, dtype=float)
    if times.shape[-1] == 1:
        return t[..., None] * rates[..., 0, :]
    return displacement(times, offsets, rates, t)


def read_only(values: ArrayLike, dtype: type = float) -> NDArray:
    """``values`` as a new read-only array of ``dtype``."""
    arr: NDArray = np.array(values, dtype=dtype)
    arr.setflags(write=False)
    return arr
