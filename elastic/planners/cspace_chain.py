"""The sampled configuration space of an arm of up to 3 links, vectorised along the link chain.

The grid has ``N = round(360 / resolution_deg)`` points per joint, ``q = i h`` with ``h = 2 pi /
N`` (the torus ``[0, 2 pi)^n``; geometry is periodic in every joint, limits are applied by the
search's window, :mod:`elastic.planners.grid_nd`). Link k depends only on the joints ``0..k``, so
its
distances are computed on the ``N^(k+1)`` grid of those joints and broadcast: the whole grid costs
``N + N^2 + ... + N^n`` link-obstacle distances instead of ``n N^n``. With ``theta_k = q_0 + ... +
q_k`` (an index ``(i_0 + ... + i_k) mod N`` into one table of unit vectors ``u``), joint positions
are

    o_0 = base,   o_{k+1} = o_k + l_k u(theta_k),

and link k's clearance to a disc ``(c, R)`` is ``|c - o_k - s e_k| - R - r_k`` with ``e_k = l_k
u(theta_k)`` and ``s = clip((c - o_k) . e_k / l_k^2, 0, 1)``
(:func:`elastic.geometry.primitives.point_segment_xy`), to a polygon the signed segment distance
of :func:`elastic.geometry.primitives.segment_polygon_xy` less ``r_k``. With self-collision the
self-distance (``Scene.clearance`` of an empty scene, which depends on ``q_1..q_{n-1}`` only) is
one more term of the min, evaluated on the ``N^(n-1)`` grid.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from elastic.geometry.angles import TWO_PI
from elastic.geometry.arm import PlanarArm
from elastic.geometry.primitives import (
    PolygonAxes,
    point_segment_xy,
    polygon_axes,
    segment_polygon_xy,
)
from elastic.geometry.scene import Scene

MAX_CELLS = 6_000_000
"""The most grid cells ``N^n`` the chain grid allocates (a 3-link arm at 2 deg: 5.8 million, 47 MB
of clearance): beyond it :class:`~elastic.planners.global_planner.GlobalPlanner` plans by
sampling."""

_CHUNK = 2_000_000  # link-obstacle distances per vectorised batch


def _link_circles(start: NDArray, e: NDArray, length: float, centers: NDArray, radii: NDArray):
    """``(...)`` least distance from the segments ``start -> start + e`` (``e`` of ``length``;
    ``start``, ``e`` ``(..., 2)``, broadcast) to the discs, one disc at a time
    (:func:`elastic.geometry.primitives.point_segment_xy`)."""
    shape = np.broadcast_shapes(start.shape, e.shape)[:-1]
    best = np.full(shape, np.inf)
    ax, ay, ex, ey = start[..., 0], start[..., 1], e[..., 0], e[..., 1]
    inv = 1.0 / (length * length)
    for c, r in zip(centers, radii, strict=True):
        np.minimum(best, point_segment_xy(c[0], c[1], ax, ay, ex, ey, inv)[0] - r, out=best)
    return best


def _link_polygons(start: NDArray, e: NDArray, length: float, axes: PolygonAxes) -> NDArray:
    """``(...)`` least signed distance from the segments ``start -> start + e`` (of ``length``)
    to the polygons ``axes`` (:func:`elastic.geometry.primitives.segment_polygon_xy`), in
    batches along axis 0."""
    a = np.broadcast_to(start, np.broadcast_shapes(start.shape, e.shape))
    e = np.broadcast_to(e, a.shape)
    inv = 1.0 / (length * length)
    per_row = max(1, int(np.prod(a.shape[1:-1])) * axes.vx.size)
    rows = max(1, _CHUNK // per_row)
    out = []
    for s in range(0, a.shape[0], rows):
        ax, ay = a[s : s + rows, ..., 0, None], a[s : s + rows, ..., 1, None]
        ex, ey = e[s : s + rows, ..., 0, None], e[s : s + rows, ..., 1, None]
        out.append(segment_polygon_xy(ax, ay, ex, ey, axes, inv))
    return np.concatenate(out, axis=0).min(axis=-1)


def chain_clearance(arm: PlanarArm, scene: Scene, n_cells: int) -> NDArray:
    """``(N,) * n`` signed clearance (length units) at the grid points ``q = i h`` (``h = 2 pi/N``).

    The value ``Scene.clearance`` gives at those configurations (to rounding), computed link by
    link on the grids of the joints each link depends on (module docstring). An obstacle with a
    non-finite number (only through the unchecked ``trusted`` constructors) makes every cell NaN:
    unknown counts as collision. Limits are not applied here (geometry is periodic).

    Args:
        arm: an arm of 1 to 3 links.
        scene: the obstacles as they are now (velocities ignored).
        n_cells: N, points per joint (>= 1); ``N^n`` must be at most :data:`MAX_CELLS`.
    """
    n = arm.n
    if n_cells**n > MAX_CELLS:
        raise ValueError(f"{n_cells}^{n} cells exceed MAX_CELLS")
    packed = scene.packed
    shape = (n_cells,) * n
    if not all(np.isfinite(a).all() for a in packed[:-1]):
        return np.full(shape, np.nan)
    angles = np.arange(n_cells) * (TWO_PI / n_cells)
    table = np.stack((np.cos(angles), np.sin(angles)), axis=-1)  # (N, 2)
    radii = arm.link_radii
    out = np.full(shape, np.inf)
    start = arm.base.reshape((1,) * n + (2,))
    index = np.zeros((1,) * n, dtype=np.int64)
    links = []
    for k, length in enumerate(arm.lengths):
        grid = [1] * n
        grid[k] = n_cells
        index = np.mod(index + np.arange(n_cells).reshape(grid), n_cells)  # theta_k's index
        e = float(length) * table[index]  # (N,)*(k+1) + (1,)*(n-k-1) + (2,)
        link = _link_circles(start, e, float(length), packed.circle_center, packed.circle_radius)
        np.minimum(out, link - radii[k], out=out)
        links.append((start, e, float(length)))
        start = start + e
    axes = polygon_axes(packed.polygon_vertices)
    for k, (a, e, length) in enumerate(links):  # polygons, where one could be the nearest
        if not len(packed.polygon_vertices):
            break
        lower = _link_circles(a, e, length, packed.polygon_center, packed.polygon_radius)
        fibre = out.max(axis=tuple(range(k + 1, n)), keepdims=True) if k + 1 < n else out
        near = np.broadcast_to(lower - radii[k] < fibre, np.broadcast_shapes(a.shape, e.shape)[:-1])
        if near.any():
            where = np.nonzero(near)
            a_n = np.broadcast_to(a, (*near.shape, 2))[where]
            e_n = np.broadcast_to(e, (*near.shape, 2))[where]
            exact = np.full(near.shape, np.inf)
            exact[where] = _link_polygons(a_n, e_n, length, axes) - radii[k]
            np.minimum(out, exact, out=out)
    if arm.self_collision and n > 2:
        out = np.minimum(out, _self_distance(arm, n_cells, angles))
    return out


def periodic(arm: PlanarArm) -> PlanarArm:
    """``arm`` without its joint limits: the geometry of the torus cells, at whose own
    configurations ``i h`` (``0 <= i < N``, possibly outside a limit) the edges are certified
    (limits are the window's business: every vertex lies within them)."""
    if not arm.has_limits:
        return arm
    radii, base = arm.link_radii.tolist(), arm.base.tolist()
    return PlanarArm(arm.lengths.tolist(), radii, None, base, arm.self_collision)


def _self_distance(arm: PlanarArm, n_cells: int, angles: NDArray) -> NDArray:
    """``(1,) + (N,) * (n - 1)``: the arm's self-distance on the grid of joints 1..n-1.

    ``Scene.clearance`` of an empty scene is the self-distance alone (issue 12's API); it does not
    depend on joint 0 (a rotation of the whole arm), which is held at a value within its limits.
    """
    n = arm.n
    lower, upper = (arm.lower, arm.upper)
    q0 = float(np.clip(0.0, lower[0], upper[0]))
    rest = np.stack(np.meshgrid(*([angles] * (n - 1)), indexing="ij"), axis=-1).reshape(-1, n - 1)
    q = np.column_stack((np.full(len(rest), q0), rest))
    # the geometry alone: a torus angle past pi is a negative joint value, not outside a limit
    return Scene().clearance(periodic(arm), q).reshape((1,) + (n_cells,) * (n - 1))
