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

and link k's clearance to a disc ``(c, R)`` is ``|c - o_k - t* u| - R - r_k`` with ``t* = clip((c
- o_k) . u, 0, l_k)`` (:func:`elastic.planners.cspace_grid._circle_clearance`), to a polygon the
signed
segment distance of :func:`elastic.geometry.primitives.segment_polygon` less ``r_k``. With
self-collision the
self-distance (``Scene.clearance`` of an empty scene, which depends on ``q_1..q_{n-1}`` only) is
one more term of the min, evaluated on the ``N^(n-1)`` grid.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from elastic.geometry.angles import TWO_PI
from elastic.geometry.arm import PlanarArm
from elastic.geometry.clearance import ClearanceKernel
from elastic.geometry.packed import PackedScene
from elastic.geometry.scene import Scene

MAX_CELLS = 6_000_000
"""The most grid cells ``N^n`` the chain grid allocates (a 3-link arm at 2 deg: 5.8 million, 47 MB
of clearance): beyond it :class:`~elastic.planners.global_planner.GlobalPlanner` plans by
sampling."""

_CHUNK = 2_000_000  # link-obstacle distances per vectorised batch


def _link_circles(start: NDArray, u: NDArray, length: float, centers: NDArray, radii: NDArray):
    """``(...)`` least distance from the segments ``start + t u`` (``t in [0, length]``) to the
    discs, one disc at a time (``start``, ``u`` ``(..., 2)``, broadcast)."""
    shape = np.broadcast_shapes(start.shape, u.shape)[:-1]
    best = np.full(shape, np.inf)
    for c, r in zip(centers, radii, strict=True):
        v0, v1 = c[0] - start[..., 0], c[1] - start[..., 1]
        dot = v0 * u[..., 0] + v1 * u[..., 1]
        t = np.clip(dot, 0.0, length)
        d2 = v0 * v0 + v1 * v1 - 2.0 * t * dot + t * t
        np.minimum(best, np.sqrt(np.maximum(d2, 0.0)) - r, out=best)
    return best


def _link_polygons(start: NDArray, e: NDArray, packed: PackedScene) -> NDArray:
    """``(...)`` least signed distance from the segments ``start -> start + e`` to the polygons:
    the separating-axis arithmetic of :class:`elastic.geometry.clearance.ClearanceKernel` (the one
    copy),
    for a one-link arm of the segments' length, in batches along axis 0."""
    a = np.broadcast_to(start, np.broadcast_shapes(start.shape, e.shape))
    e = np.broadcast_to(e, a.shape)
    length = float(np.hypot(*e.reshape(-1, 2)[0]))
    kernel = ClearanceKernel(PlanarArm((length,)), packed)
    per_row = max(1, int(np.prod(a.shape[1:-1])) * packed.polygon_vertices[..., 0].size)
    rows = max(1, _CHUNK // per_row)
    out = []
    for s in range(0, a.shape[0], rows):
        ax, ay = a[s : s + rows, ..., 0, None], a[s : s + rows, ..., 1, None]
        dx, dy = e[s : s + rows, ..., 0, None], e[s : s + rows, ..., 1, None]
        out.append(kernel._polygons(ax, ay, dx, dy, None))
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
        u = table[index]
        link = _link_circles(start, u, float(length), packed.circle_center, packed.circle_radius)
        np.minimum(out, link - radii[k], out=out)
        links.append((start, e, u, float(length)))
        start = start + e
    for k, (a, e, u, length) in enumerate(links):  # polygons, where one could be the nearest
        if not len(packed.polygon_vertices):
            break
        lower = _link_circles(a, u, length, packed.polygon_center, packed.polygon_radius)
        fibre = out.max(axis=tuple(range(k + 1, n)), keepdims=True) if k + 1 < n else out
        near = np.broadcast_to(lower - radii[k] < fibre, np.broadcast_shapes(a.shape, e.shape)[:-1])
        if near.any():
            where = np.nonzero(near)
            a_n = np.broadcast_to(a, (*near.shape, 2))[where]
            e_n = np.broadcast_to(e, (*near.shape, 2))[where]
            exact = np.full(near.shape, np.inf)
            exact[where] = _link_polygons(a_n, e_n, packed) - radii[k]
            np.minimum(out, exact, out=out)
    if arm.self_collision and n > 2:
        out = np.minimum(out, _self_distance(arm, n_cells, angles))
    return out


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
    return Scene().clearance(arm, q).reshape((1,) + (n_cells,) * (n - 1))
