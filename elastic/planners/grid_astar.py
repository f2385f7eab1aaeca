"""The grid search of :mod:`elastic.planners.grid_graph` by compiled, lazily evaluated A*.

:func:`astar_search` returns what :func:`elastic.planners.grid_search.reference_search` returns
(rows from the start exactly to one goal exactly through window vertices, and the goal's index)
on the same graph: the same window, vertices, certified edges and start and goal links. It
evaluates only the cells and edges the search reaches (:mod:`elastic.planners.grid_astar_kernels`)
instead of the whole C-space grid, and its path is a shortest one in the graph (A* with a
consistent heuristic), of the reference's length; among paths of equal length it may pick
another. It applies when the compiled kernels are on (:func:`elastic.jit.compiled`), the arm has
1 to 3 links and no self-collision pairs, and every obstacle number is finite
(:func:`elastic.planners.segments.kernel_geometry`); otherwise the caller runs the reference.
"""

from __future__ import annotations

import functools
import math
import threading
from typing import Any

import numpy as np
from numpy.typing import NDArray

from elastic import jit
from elastic.geometry.angles import TWO_PI
from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Circle, Scene
from elastic.planners.cspace_grid import grid_size
from elastic.planners.grid_graph import MAX_LINKS, Window, links, no_path, offsets, window
from elastic.planners.segments import EDGE_DEPTH, SegmentChecker, kernel_geometry, shortcut

_WARM = threading.Event()  # the paper arm's (2 links), what jit.warm_up compiles
_WARM_N = {1: threading.Event(), 3: threading.Event()}
_KEEP_BYTES = 64 << 20  # a thread keeps its scratch arrays up to this size between searches
_GENERATIONS = 126  # stamps 1..126 fit the uint8 stamp arrays (2 gen + 1 <= 253)


def applies(arm: PlanarArm, scene: Scene) -> bool:
    """The compiled search covers this query: kernels on, 1-3 links, no self-collision pairs, a
    finite scene."""
    return arm.n <= MAX_LINKS and kernel_geometry(arm, scene) is not None


def warm_up(n: int = 2) -> None:
    """Compile (or load from numba's disk cache) the search's kernel for ``n``-link arms (1 to 3;
    one specialisation per n) and the certificates' kernels (one for every arm) now, once per
    process.

    ``GlobalPlanner`` calls it on construction, so the first plan in a control loop does not
    wait for the compiler (about 10 s uncached, 0.5-1 s to import numba and load the cache).
    """
    flag = _WARM if n == 2 else _WARM_N.get(n)
    if flag is None or flag.is_set() or not jit.compiled():
        return
    flag.set()
    arm = PlanarArm((10.0, 7.0, 5.0)[:n] if n < 3 else (8.0, 6.0, 4.0))
    scene = Scene([Circle((-8.0, 8.0), 1.0)])
    start = np.array([np.pi / 2, np.pi / 4, 0.3])[:n]
    goal = np.array([3 * np.pi / 4, np.pi / 2, 0.3])[:n]
    check = SegmentChecker(arm, scene, 0.0)
    rows, _ = astar_search(arm, scene, start, [goal], 0.0, 30.0, check)
    shortcut(check, rows)


_LOCAL = threading.local()


def _scratch(cells: int, n_fwd: int, size: int) -> tuple:
    """This thread's reusable search arrays (grown on demand) and a new stamp: ``(gen, rho,
    known, edges, dist, seen, pred, conn_at, keys, ids)`` (:func:`grid_astar_kernels.astar`).

    Reused because first touching megabytes of freshly mapped memory (the kernel zeroing pages)
    would cost more than a search; entries are valid only where stamped with the search's stamp,
    so nothing is cleared between searches (the uint8 stamps once every ``_GENERATIONS``). One
    set per thread: concurrent plans in worker threads do not share them.
    """
    s = getattr(_LOCAL, "arrays", None)
    if s is None or s["cells"] < cells or s["edges"] < cells * n_fwd or s["vertices"] < size + 2:
        c, e, v = cells, cells * n_fwd, size + 2
        if s is not None:
            c, e, v = max(c, s["cells"]), max(e, s["edges"]), max(v, s["vertices"])
        s = {
            "cells": c, "edges": e, "vertices": v, "gen": 0,
            "torus": (np.empty(c), np.zeros(c, np.uint8), np.zeros(e, np.uint8)),
            "window": (np.empty(v), np.zeros(v, np.uint8), np.empty(v, np.int64),
                       np.zeros(v, np.uint8)),
            "heap": (np.empty(v // 4 + 1024), np.empty(v // 4 + 1024, np.int64)),
        }  # fmt: skip
        s["bytes"] = sum(a.nbytes for part in ("torus", "window", "heap") for a in s[part])
        _LOCAL.arrays = s
    s["gen"] += 1
    if s["gen"] > _GENERATIONS:  # the stamps wrap: clear them
        for a in (*s["torus"][1:], s["window"][1], s["window"][3]):
            a[:] = 0
        s["gen"] = 1
    return (s["gen"], *s["torus"], *s["window"], *s["heap"])


@functools.lru_cache(maxsize=64)
def _constants(n_cells: int, reach: tuple[float, ...]) -> tuple[NDArray, ...]:
    """The kernel's arrays that depend only on the grid and the arm's reach (not to be written):
    ``(u (N,
    2) unit vectors at the grid angles, fwd (F, n), slots (2F, n), bounds (F,) the forward edges'
    bubble bounds, weights (2F,) rad, tdelta (F,) torus-cell id deltas)``."""
    n, step = len(reach), 2 * math.pi / n_cells
    angles = np.arange(n_cells) * (TWO_PI / n_cells)
    u = np.stack((np.cos(angles), np.sin(angles)), axis=-1)  # as chain_clearance
    fwd = offsets(n)
    slots = np.concatenate((fwd, -fwd))
    r = np.array(reach)
    bounds = np.array([float(np.abs(d * step) @ r) for d in fwd])  # bubble_bound
    weights = np.sqrt(np.sum(slots * slots, axis=1)) * step
    tdelta = fwd @ (n_cells ** np.arange(n - 1, -1, -1, dtype=np.int64))
    return u, fwd.copy(), slots, bounds, weights, tdelta


def _keep(keys: NDArray, ids: NDArray) -> None:
    """Keep the (possibly grown) heap for the next search, or all scratch if it grew too big."""
    s = _LOCAL.arrays
    if keys is not s["heap"][0]:  # grown
        s["bytes"] += keys.nbytes + ids.nbytes - s["heap"][0].nbytes - s["heap"][1].nbytes
        s["heap"] = (keys, ids)
    if s["bytes"] > _KEEP_BYTES:
        _LOCAL.arrays = None


def astar_search(
    arm: PlanarArm,
    scene: Scene,
    start: NDArray,
    goals: list[NDArray],
    margin: float,
    resolution_deg: float,
    check: SegmentChecker | None = None,
    win: Window | None = None,
) -> tuple[NDArray, int]:
    """A shortest certified grid path from ``start`` to one of ``goals`` (see module); call only
    when :func:`applies`. ``check`` is the scene's compiled certificate (built when None),
    ``win`` the query's :func:`elastic.planners.grid_graph.window` (computed when None).

    Returns:
        ``(rows (K, n), g)``: from ``start`` exactly through window vertices to ``goals[g]``
        exactly (rad).

    Raises:
        PlanningError: no certified path in the grid graph.
    """
    from elastic.planners import grid_astar_kernels as k

    check = check if check is not None else SegmentChecker(arm, scene, margin)
    geo = check.geo
    assert geo is not None, "astar_search needs the compiled kernels (applies())"
    n, n_cells = arm.n, grid_size(resolution_deg)
    win = win if win is not None else window(arm, start, goals, n_cells)
    u, fwd, slots, bounds, weights, tdelta = _constants(n_cells, tuple(arm.reach.tolist()))

    def vertex_rho(ids: NDArray) -> NDArray:
        return k.cells_rho(win.cells(ids), n, u, geo, check.margin)

    ends = check.rho(np.vstack((start, *goals)))
    link = links(win, start, goals, ends, vertex_rho, check.free)
    wdelta = slots @ np.array(win.strides, dtype=np.int64)
    first = win.first.astype(np.int64)
    torus = np.mod(first[:, None] + np.arange(max(win.shape), dtype=np.int64), n_cells)
    first_t = tuple(int(x) for x in first)  # tuples: the kernel is specialised per n
    search: Any = k.astar  # a numba dispatcher
    g, chain, keys, ids = search(
        u, geo, check.reach, check.margin, EDGE_DEPTH, fwd, bounds, slots, weights, wdelta, tdelta,
        win.step, first_t, tuple(win.shape), torus,
        *_scratch(n_cells**n, len(fwd), win.size), *link[:2],
        np.array(goals, dtype=float).reshape(-1, n), *link[2:],
    )  # fmt: skip
    _keep(keys, ids)
    if g < 0:
        raise no_path(resolution_deg, n_cells, n, margin)
    return np.vstack((start, win.configs(chain).reshape(-1, n), goals[int(g)])), int(g)


jit.register_warm_up(warm_up)
