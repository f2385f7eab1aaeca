"""Shortest-path search of the C-space grid graph of an arm of 1 to 3 links, complete at the
resolution.

:func:`grid_search` searches the graph of :mod:`elastic.planners.grid_graph` (the window on the
torus's cover, the ``3^n - 1``-connected neighbours with certified edges, the start's and goals'
links) by the compiled A* of :mod:`elastic.planners.grid_astar` where it applies, else by
:func:`reference_search`, its numpy reference: both return a shortest path in the graph whenever
one exists (among paths of equal length they may differ), so the search is complete at the
resolution among paths that stay in the window.

The reference takes every cell's clearance from
:func:`elastic.planners.cspace_chain.chain_clearance` and certifies an edge when the search
first needs it (one verdict per torus cell and forward offset at the cell's configuration, bubble
bound then bisection, :class:`elastic.planners.segments.SegmentChecker` of
:func:`elastic.planners.cspace_chain.periodic`). It is a label-correcting search run a layer at
a time in numpy: every vertex whose distance fell is relaxed along its edges in the next layer,
unless its distance plus the grid-distance heuristic ``h`` (admissible,
:mod:`elastic.planners.grid_astar_kernels`) reaches the best path to a goal found so far. With
positive weights it ends with the shortest distances of every vertex a shorter path could pass
through (Bellman 1958, Ford 1956; the pruning as in A*, Hart, Nilsson & Raphael 1968).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Scene
from elastic.planners import grid_astar
from elastic.planners.certify import bubble_bound
from elastic.planners.cspace_chain import chain_clearance, periodic
from elastic.planners.cspace_grid import grid_size
from elastic.planners.grid_graph import (
    MAX_LINKS,
    Links,
    Window,
    links,
    no_path,
    offsets,
    window,
)
from elastic.planners.segments import SegmentChecker

_SQRT2_1 = math.sqrt(2.0) - 1.0
_SQRT3_2 = math.sqrt(3.0) - math.sqrt(2.0)


def grid_search(
    arm: PlanarArm,
    scene: Scene,
    start: NDArray,
    goals: list[NDArray],
    margin: float,
    resolution_deg: float,
    check: SegmentChecker | None = None,
    win: Window | None = None,
) -> tuple[NDArray, int]:
    """A shortest certified grid path from ``start`` to one of ``goals`` (module docstring).

    Args:
        start: ``(n,)``; goals: ``(n,)`` collision-free configurations within the limits (rad),
            each reached as given (a goal a full turn away is a full turn of motion).
        margin: required clearance (length units); resolution_deg: the grid's spacing.
        check: the scene's segment certificate for ``arm`` (built when None).
        win: the query's :func:`elastic.planners.grid_graph.window` (computed when None).

    Returns:
        ``(rows (K, n), g)``: from ``start`` exactly through window vertices to ``goals[g]``
        exactly.

    Raises:
        PlanningError: no certified path in the grid graph.
    """
    check = check if check is not None else SegmentChecker(arm, scene, margin)
    compiled = arm.n <= MAX_LINKS and check.geo is not None  # grid_astar.applies
    search = grid_astar.astar_search if compiled else reference_search
    return search(arm, scene, start, goals, margin, resolution_deg, check, win)


def reference_search(
    arm: PlanarArm,
    scene: Scene,
    start: NDArray,
    goals: list[NDArray],
    margin: float,
    resolution_deg: float,
    check: SegmentChecker | None = None,
    win: Window | None = None,
) -> tuple[NDArray, int]:
    """:func:`grid_search` in numpy (module docstring), for any arm of 1 to 3 links whose
    ``N^n`` cells fit :data:`elastic.planners.cspace_chain.MAX_CELLS`."""
    check = check if check is not None else SegmentChecker(arm, scene, margin)
    n_cells = grid_size(resolution_deg)
    win = win if win is not None else window(arm, start, goals, n_cells)
    rho = (chain_clearance(arm, scene, n_cells) - margin).ravel()
    ends = check.rho(np.vstack((start, *goals)))
    link = links(win, start, goals, ends, lambda ids: rho[win.cells(ids)], check.free)
    cells = check if arm is periodic(arm) else SegmentChecker(periodic(arm), scene, margin)
    chain, g = _shortest(_Edges(arm, cells, rho, win), win, link, np.array(goals))
    if g < 0:
        raise no_path(resolution_deg, n_cells, arm.n, margin)
    return np.vstack((start, win.configs(chain).reshape(-1, arm.n), goals[g])), g


class _Edges:
    """Lazily certified grid edges, one verdict per torus cell and forward offset."""

    def __init__(self, arm: PlanarArm, check: SegmentChecker, rho: NDArray, win: Window):
        self.check, self.rho, self.win = check, rho, win
        self.forward = offsets(arm.n)
        self.verdict = np.full((rho.size, len(self.forward)), -1, dtype=np.int8)
        self.bound = np.array([float(bubble_bound(arm, d * win.step)) for d in self.forward])

    def free(self, cells: NDArray, o: NDArray) -> NDArray:
        """``(K,)`` bool: the forward edges ``o (K,)`` from the flat torus cells ``cells (K,)``."""
        key = cells * len(self.forward) + o
        verdict = self.verdict.reshape(-1)
        todo = verdict[key] < 0
        if todo.any():
            win, n = self.win, self.forward.shape[1]
            new = np.unique(key[todo])
            cell, off = np.divmod(new, len(self.forward))
            grid = (win.n_cells,) * n
            idx = np.array(np.unravel_index(cell, grid), dtype=np.int64).reshape(n, -1)
            step = self.forward[off].T
            ra = self.rho[cell]
            rb = self.rho[np.ravel_multi_index(tuple((idx + step) % win.n_cells), grid)]
            ok = (ra > 0) & (rb > 0) & (self.bound[off] < ra + rb)
            unsure = np.flatnonzero((ra > 0) & (rb > 0) & ~ok)
            if unsure.size:
                qa = idx[:, unsure].T * win.step
                qb = qa + step[:, unsure].T * win.step
                ok[unsure] = self.check.free(qa, qb, ra[unsure], rb[unsure])
            verdict[new] = ok
        return verdict[key] == 1


def _grid_distance(dq: NDArray) -> NDArray:
    """``(...)`` the grid distance (rad) of joint steps ``dq (..., n)``: ``d_1 + (sqrt 2 - 1) d_2
    + (sqrt 3 - sqrt 2) d_3`` with ``|dq|`` sorted down (``grid_astar_kernels.grid_distance``)."""
    d = -np.sort(-np.abs(dq), axis=-1)
    d = np.concatenate((d, np.zeros((*d.shape[:-1], 3 - d.shape[-1]))), axis=-1)
    return d[..., 0] + _SQRT2_1 * d[..., 1] + _SQRT3_2 * d[..., 2]


def _heuristic(q: NDArray, goals: NDArray, slack: NDArray) -> NDArray:
    """``(K,)`` the grid distance from ``q (K, n)`` to the nearest of ``goals (G, n)`` less that
    goal's ``slack (G,)``, at least 0 (and shrunk by 1e-9 against rounding, as the kernel's)."""
    h = _grid_distance(q[:, None, :] - goals[None]) - slack
    return np.maximum(h.min(axis=1), 0.0) * (1.0 - 1e-9)


def _shortest(edges: _Edges, win: Window, link: Links, goals: NDArray) -> tuple[NDArray, int]:
    """The label-correcting search (module docstring): ``(window vertex ids start to goal, goal
    index)``, goal index -1 when no goal is reached."""
    dist = np.full(win.size, np.inf)
    pred = np.full(win.size, -2, dtype=np.int64)  # -2 unseen, -1 joined to the start
    dist[link.start_ids], pred[link.start_ids] = link.start_len, -1
    to_goal = np.full(win.size, np.inf)  # each vertex's shortest connector (the first of equals)
    goal_of = np.full(win.size, -1, dtype=np.int64)
    for v, length, g in zip(link.conn_ids, link.conn_len, link.conn_goal, strict=True):
        if length < to_goal[v]:
            to_goal[v], goal_of[v] = length, g
    slack = np.zeros(len(goals))
    if link.conn_ids.size:  # the most a goal's grid distance exceeds a connector's length
        over = _grid_distance(win.configs(link.conn_ids) - goals[link.conn_goal]) - link.conn_len
        np.maximum.at(slack, link.conn_goal, over)
    g_best = int(np.argmin(link.direct)) if np.isfinite(link.direct).any() else -1
    best, last = (float(link.direct[g_best]) if g_best >= 0 else np.inf), -1
    forward = edges.forward
    slots = np.concatenate((forward, -forward))  # (2F, n)
    strides = np.array([math.prod(win.shape[k + 1 :]) for k in range(len(win.shape))])
    weights = np.sqrt(np.sum(slots * slots, axis=1)) * win.step
    offset = np.arange(len(slots)) % len(forward)
    shape = np.array(win.shape)[:, None, None]
    frontier = link.start_ids
    while frontier.size:
        f = np.unique(frontier)
        hit = f[goal_of[f] >= 0]
        if hit.size:
            total = dist[hit] + to_goal[hit]
            j = int(np.argmin(total))
            if total[j] < best:
                best, g_best, last = float(total[j]), int(goal_of[hit[j]]), int(hit[j])
        f = f[dist[f] + _heuristic(win.configs(f), goals, slack) < best]
        idx = win.multi(f)  # (n, K)
        nb_idx = idx[:, None, :] + slots.T[:, :, None]  # (n, 2F, K)
        inside = np.all((nb_idx >= 0) & (nb_idx < shape), axis=0)  # (2F, K)
        slot, col = np.nonzero(inside)
        # the forward edge of this vertex's cell, or the neighbour's forward edge back to it
        lower = np.where(slot < len(forward), win.torus(idx)[col], win.torus(nb_idx[:, slot, col]))
        ok = edges.free(lower, offset[slot])
        slot, col = slot[ok], col[ok]
        via, nd = f[col], dist[f[col]] + weights[slot]
        nb = via + slots[slot] @ strides
        order = np.lexsort((nd, nb))  # per neighbour its shortest candidate first
        nb, nd, via = nb[order], nd[order], via[order]
        first = np.ones(len(nb), dtype=bool)
        first[1:] = nb[1:] != nb[:-1]
        nb, nd, via = nb[first], nd[first], via[first]
        better = nd < dist[nb]
        frontier = nb[better]
        dist[frontier], pred[frontier] = nd[better], via[better]
    if g_best < 0:
        return np.zeros(0, dtype=np.int64), -1
    chain = []
    while last >= 0:
        chain.append(last)
        last = int(pred[last])
    return np.array(chain[::-1], dtype=np.int64), g_best
