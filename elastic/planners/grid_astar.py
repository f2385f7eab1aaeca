"""The grid search of :mod:`elastic.planners.grid_search` by compiled, lazily evaluated A*.

:func:`astar_search` returns what :func:`elastic.planners.grid_search.grid_search` returns (rows
from the
start exactly to one goal exactly, through window vertices, and the goal's index) for the same
graph: the same window, vertices, certified edges and start and goal connectors. It evaluates
only the vertices and edges the search reaches (:mod:`elastic.planners.grid_astar_kernels`) instead
of the
whole C-space grid, and its path is a shortest one in the graph (A* with a consistent
heuristic), of the length Dijkstra's has; among paths of equal length it may pick another.

It applies when the compiled kernels are on (:func:`elastic.jit.compiled`), the arm has 2
links and every obstacle number is finite (discs and polygons); otherwise the caller runs the
reference (``cspace_grid`` + ``grid_search``).
"""

from __future__ import annotations

import threading
from typing import Any

import numpy as np
from numpy.typing import NDArray

from elastic import jit
from elastic.errors import PlanningError
from elastic.geometry.angles import TWO_PI
from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Circle, Scene
from elastic.planners.certify import bubble_bound
from elastic.planners.cspace_grid import grid_size
from elastic.planners.grid_search import (
    _NEIGHBOURS,
    _SLOTS,
    EDGE_DEPTH,
    SHORTCUT_CANDIDATES,
    SHORTCUT_DEPTH,
    Window,
    window,
)

_WARM = threading.Event()


def warm_up() -> None:
    """Compile (or load from numba's disk cache) the search's kernels now, once per process.

    ``GlobalPlanner`` calls it on construction, so the first plan in a control loop does not
    wait for the compiler (about 10 s uncached, 0.5-1 s to import numba and load the cache).
    """
    if _WARM.is_set() or not jit.compiled():
        return
    _WARM.set()
    arm = PlanarArm((10.0, 7.0))
    scene = Scene([Circle((-8.0, 8.0), 1.0)])
    start, goal = np.array([np.pi / 2, np.pi / 4]), np.array([3 * np.pi / 4, np.pi / 2])
    rows, _ = astar_search(arm, scene, start, [goal], 0.0, 30.0)
    shortcut(arm, scene, rows, 0.0)


def applies(arm: PlanarArm, scene: Scene) -> bool:
    """The compiled search covers this query: kernels on, 2 links, a finite scene."""
    if not jit.compiled() or arm.n != 2:
        return False
    return bool(all(np.isfinite(a).all() for a in scene.packed[:-1]))


class _Geometry:
    """The arrays the kernels read: grid unit vectors, discs, the arm, the edges' bounds."""

    def __init__(self, arm: PlanarArm, scene: Scene, n: int, margin: float) -> None:
        step = TWO_PI / n
        angles = np.arange(n) * step
        self.u = np.stack((np.cos(angles), np.sin(angles)), axis=-1)  # as cspace_grid
        pk = scene.packed
        self.centers = np.ascontiguousarray(pk.circle_center, dtype=float).reshape(-1, 2)
        self.radii = np.ascontiguousarray(pk.circle_radius, dtype=float)
        if len(pk.polygon_index):
            from elastic.geometry import distance_kernels as _kernels_distance

            self.sat = _kernels_distance.prepare_sat(
                np.ascontiguousarray(pk.polygon_vertices, dtype=float)
            )
        else:
            self.sat = (np.zeros((0, 0)),) * 9
        self.lengths = np.asarray(arm.lengths, dtype=float)
        self.reach = np.asarray(arm.reach, dtype=float)
        self.link_radius, self.margin = float(arm.link_radius), float(margin)
        dq = _NEIGHBOURS.astype(float) * step  # (4, 2), as grid_search's edges
        self.dq = dq
        self.bounds = np.array([float(bubble_bound(arm, d)) for d in dq])

    def cells_rho(self, cells: NDArray) -> NDArray:
        from elastic.planners import grid_astar_kernels as k

        return k.cells_rho(
            cells, self.u, self.centers, self.radii, self.lengths, self.link_radius, self.margin,
            self.sat,
        )  # fmt: skip

    def segments_free(
        self, qa: NDArray, qb: NDArray, ra: NDArray, rb: NDArray, depth: int = EDGE_DEPTH
    ) -> NDArray:
        """``grid_search.segments_free`` of the segments ``qa -> qb`` (compiled)."""
        from elastic.planners import grid_astar_kernels as k

        qa, qb = (np.ascontiguousarray(np.broadcast_to(x, qb.shape), dtype=float) for x in (qa, qb))
        return k.segments_free(
            qa, qb, np.asarray(ra, float), np.asarray(rb, float), self.reach, self.lengths,
            self.centers, self.radii, self.link_radius, self.margin, depth, self.sat,
        )  # fmt: skip


_LOCAL = threading.local()


def _scratch(n: int, size: int) -> tuple:
    """This thread's reusable search arrays (grown on demand) with a new stamp.

    Reused because first touching tens of freshly mapped megabytes (the kernel zeroing huge pages)
    would cost more than the search; entries are valid only where stamped with the search's
    stamp, so nothing is cleared between searches. One set per thread: concurrent plans in
    worker threads do not share them.
    """
    s = getattr(_LOCAL, "arrays", None)
    if s is None or s["cells"] < n * n or s["vertices"] < size + 2:
        cells, vertices = max(n * n, 0 if s is None else s["cells"]), size + 2
        if s is not None:
            vertices = max(vertices, s["vertices"])
        s = _LOCAL.arrays = {
            "cells": cells, "vertices": vertices, "gen": 0,
            "torus": (np.empty(cells), np.zeros(cells, np.int64), np.zeros(4 * cells, np.int64)),
            "window": (
                np.empty(vertices), np.zeros(vertices, np.int64), np.empty(vertices, np.int64),
                np.empty(9 * vertices), np.empty(9 * vertices, np.int64), np.empty(vertices),
                np.empty(vertices, np.int64), np.zeros(vertices, np.int64),
            ),
        }  # fmt: skip
    s["gen"] += 1
    return (s["gen"], *s["torus"], *s["window"])


def shortcut(arm: PlanarArm, scene: Scene, rows: NDArray, margin: float) -> NDArray:
    """``grid_search.shortcut`` with its jumps certified by the compiled ``segments_free``."""
    geo = _Geometry(arm, scene, 4, margin)  # the grid size is not used
    rho = scene.kernel(arm).clearance(rows) - margin
    out = [0]
    i, last = 0, len(rows) - 1
    while i < last:
        cand = np.unique(np.linspace(i + 1, last, SHORTCUT_CANDIDATES).round().astype(int))
        cand = cand[cand > i + 1]
        nxt = i + 1
        if cand.size:
            ok = geo.segments_free(
                rows[i], rows[cand], np.full(cand.size, rho[i]), rho[cand], SHORTCUT_DEPTH
            )
            if np.any(ok):
                nxt = int(cand[ok].max())
        out.append(nxt)
        i = nxt
    return rows[out]


def _connections(geo: _Geometry, q: NDArray, rho_q: float, win: Window) -> tuple[NDArray, NDArray]:
    """Certified segments from ``q`` to the 4 x 4 window vertices around it: ``(ids, lengths)``
    (``grid_search._connections``)."""
    ids = win.around(q)
    qb = win.configs(ids)
    ok = geo.segments_free(q, qb, np.full(len(ids), rho_q), geo.cells_rho(win.cells(ids)))
    return ids[ok], np.maximum(np.linalg.norm(qb - q, axis=1)[ok], 1e-12)


def astar_search(
    arm: PlanarArm,
    scene: Scene,
    start: NDArray,
    goals: list[NDArray],
    margin: float,
    resolution_deg: float,
) -> tuple[NDArray, int]:
    """Shortest certified grid path from ``start`` to the nearest of ``goals`` (see module).

    Call only when :func:`applies`. Returns ``(rows (K, 2), goal index)``.

    Raises:
        PlanningError: no certified path in the grid graph.
    """
    from elastic.planners import grid_astar_kernels as k

    n = grid_size(resolution_deg)
    geo = _Geometry(arm, scene, n, margin)
    win = window(start, goals, n)
    clear = scene.kernel(arm).clearance(np.vstack((start, *goals))) - margin
    rho_s = float(clear[0])
    start_ids, start_w = _connections(geo, start, rho_s, win)
    conn_ids, conn_len, conn_goal, direct = [], [], [], []
    for g, goal in enumerate(goals):
        ids, lens = _connections(geo, goal, float(clear[g + 1]), win)
        conn_ids.append(ids)
        conn_len.append(lens)
        conn_goal.append(np.full(len(ids), g, dtype=np.int64))
        ok = geo.segments_free(start[None], goal[None], clear[:1], clear[g + 1 : g + 2])[0]
        direct.append(float(np.linalg.norm(goal - start)) if ok else np.inf)
    weights = np.hypot(_SLOTS[:, 0], _SLOTS[:, 1]) * win.step
    geo_t = (
        geo.u, geo.centers, geo.radii, geo.sat, geo.lengths, geo.reach, geo.link_radius, geo.margin,
        EDGE_DEPTH, geo.bounds, geo.dq, _SLOTS,
    )  # fmt: skip
    first = win.first.astype(np.int64)
    win_t = (n, win.step, int(first[0]), int(first[1]), win.shape[1], win.size, weights)
    links = (
        np.asarray(start, dtype=float),
        start_ids.astype(np.int64),
        start_w.astype(float),
        np.array(goals, dtype=float).reshape(-1, 2),
        np.concatenate(conn_ids).astype(np.int64),
        np.concatenate(conn_len).astype(float),
        np.concatenate(conn_goal),
        np.array(direct),
    )
    search: Any = k.astar  # a numba dispatcher
    g, vertices = search(*geo_t, *win_t, *_scratch(n, win.size), *links)
    if g < 0:
        raise PlanningError(
            f"no path at resolution {resolution_deg:g} deg ({n}x{n} grid, margin {margin:g}): "
            "the goal is not connected to the start through certified free grid edges"
        )
    return np.vstack((start, win.configs(vertices).reshape(-1, 2), goals[g])), int(g)


jit.register_warm_up(warm_up)
