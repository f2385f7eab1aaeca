"""The n-link grid search of :mod:`elastic.planners.grid_nd` by compiled, lazily evaluated A*.

:func:`astar_search` returns what :func:`elastic.planners.grid_nd.grid_search_nd` returns (rows
from the
start exactly to one goal exactly through window vertices, and the goal's index) on the same
graph: the same window, vertices, certified edges and connectors
(:mod:`elastic.planners.grid_nd_kernels`
evaluates only the cells and edges the search reaches). Its path is a shortest one in the graph
(A*), where the reference's breadth-first path has the fewest edges; both find a path exactly when
one exists. It applies when the compiled kernels are on (:func:`elastic.jit.compiled`), the arm
has 1 to 3 links and no self-collision check, and every obstacle number is finite; otherwise the
caller runs the reference.
"""

from __future__ import annotations

import threading
from typing import Any

import numpy as np
from numpy.typing import NDArray

from elastic import jit
from elastic.errors import PlanningError
from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Circle, Scene
from elastic.planners.certify import bubble_bound
from elastic.planners.grid_nd import MAX_LINKS, Window, offsets, window
from elastic.planners.grid_search import EDGE_DEPTH

_WARM = threading.Event()


def applies(arm: PlanarArm, scene: Scene) -> bool:
    """The compiled search covers this query: kernels on, 1-3 links, no self-collision check,
    a finite scene."""
    if not jit.compiled() or arm.n > MAX_LINKS or arm.self_collision:
        return False
    return bool(all(np.isfinite(a).all() for a in scene.packed[:-1]))


def geometry(arm: PlanarArm, scene: Scene) -> tuple | None:
    """The compiled kernels' arguments for ``arm`` (any number of links) in ``scene``, or None
    where they do not apply (kernels off, a self-collision check, a non-finite scene)."""
    if not jit.compiled() or arm.self_collision:
        return None
    if not all(np.isfinite(a).all() for a in scene.packed[:-1]):
        return None
    return _geometry(arm, scene)


def warm_up() -> None:
    """Compile (or load from numba's disk cache) the kernels now, once per process."""
    if _WARM.is_set() or not jit.compiled():
        return
    _WARM.set()
    arm = PlanarArm((8.0, 6.0, 4.0))
    scene = Scene([Circle((0.0, 12.0), 2.0)])
    astar_search(arm, scene, np.full(3, 0.3), [np.array([2.8, 0.3, 0.3])], 0.0, 30.0)


def _geometry(arm: PlanarArm, scene: Scene) -> tuple:
    from elastic.geometry import distance_kernels as _kernels_distance

    pk = scene.packed
    if len(pk.polygon_index):
        sat = _kernels_distance.prepare_sat(np.ascontiguousarray(pk.polygon_vertices, float))
    else:
        sat = (np.zeros((0, 0)),) * 9
    return (
        np.ascontiguousarray(arm.lengths, dtype=float),
        np.ascontiguousarray(arm.link_radii),
        np.ascontiguousarray(arm.base),
        np.ascontiguousarray(pk.circle_center, dtype=float).reshape(-1, 2),
        np.ascontiguousarray(pk.circle_radius, dtype=float),
        tuple(sat),
    )


def _connectors(k: Any, geo: tuple, reach: NDArray, margin: float, q: NDArray, rho_q: float,
                win: Window) -> tuple[NDArray, NDArray]:  # fmt: skip
    """Certified segments from ``q`` to the window block around it: ``(ids, lengths)``."""
    ids = win.around(q)
    if not ids.size:
        return ids, np.zeros(0)
    qb = np.ascontiguousarray(win.configs(ids))
    rb = k.configs_rho(qb, geo, margin)
    qa = np.ascontiguousarray(np.broadcast_to(q, qb.shape))
    ok = k.segments_free(qa, qb, np.full(len(ids), rho_q), rb, reach, geo, margin, EDGE_DEPTH)
    return ids[ok], np.maximum(np.linalg.norm(qb - q, axis=1)[ok], 1e-12)


def astar_search(
    arm: PlanarArm,
    scene: Scene,
    start: NDArray,
    goals: list[NDArray],
    margin: float,
    resolution_deg: float,
) -> tuple[NDArray, int]:
    """A shortest certified grid path from ``start`` to one of ``goals`` (see module); call only
    when :func:`applies`. Returns ``(rows (K, n), goal index)``.

    Raises:
        PlanningError: no certified path in the grid graph.
    """
    from elastic.planners import grid_nd_kernels as k

    n_cells = round(360.0 / resolution_deg)
    win = window(arm, start, goals, n_cells)
    geo = _geometry(arm, scene)
    reach = np.ascontiguousarray(arm.reach, dtype=float)
    ends = k.configs_rho(np.ascontiguousarray(np.vstack((start, *goals))), geo, margin)
    start_ids, start_w = _connectors(k, geo, reach, margin, start, float(ends[0]), win)
    conn_ids, conn_len, conn_goal, direct = [], [], [], []
    for g, goal in enumerate(goals):
        ids, lens = _connectors(k, geo, reach, margin, goal, float(ends[g + 1]), win)
        conn_ids.append(ids)
        conn_len.append(lens)
        conn_goal.append(np.full(len(ids), g, dtype=np.int64))
        pair = (start[None], goal[None], ends[:1], ends[g + 1 : g + 2])
        ok = k.segments_free(*pair, reach, geo, margin, EDGE_DEPTH)[0]
        direct.append(float(np.linalg.norm(goal - start)) if ok else np.inf)
    fwd = offsets(arm.n)
    bounds = np.array([float(bubble_bound(arm, d * win.step)) for d in fwd])
    search: Any = k.astar  # a numba dispatcher
    g, chain = search(
        n_cells, win.step, win.first.astype(np.int64), np.array(win.shape, dtype=np.int64), fwd,
        bounds, reach, geo, float(margin), EDGE_DEPTH, start_ids.astype(np.int64),
        start_w.astype(float), np.array(goals, dtype=float).reshape(-1, arm.n),
        np.concatenate(conn_ids).astype(np.int64), np.concatenate(conn_len).astype(float),
        np.concatenate(conn_goal), np.array(direct),
    )  # fmt: skip
    if g < 0:
        raise PlanningError(
            f"no path at resolution {resolution_deg:g} deg ({n_cells}^{arm.n} grid, margin "
            f"{margin:g}): the goal is not connected to the start through certified free grid "
            "edges"
        )
    return np.vstack((start, win.configs(chain).reshape(-1, arm.n), goals[g])), int(g)
