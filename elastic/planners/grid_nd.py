"""Breadth-first search on the C-space grid of an arm of 1 to 3 links, complete at the resolution.

The graph of :mod:`elastic.planners.grid_search` in n dimensions: vertices are the grid
configurations
``(first + u) h`` (``h = 2 pi / N``) of a window on the torus's cover spanning start and goals
with ``WINDOW_MARGIN`` to spare per joint, so a plan ends at the goal as given; a limited joint is
an interval, never wrapped: its window holds only the grid values within ``[lower, upper]``. A
vertex's clearance is its torus cell's (:func:`elastic.planners.cspace_chain.chain_clearance`).
Edges join
the ``3^n - 1`` neighbours (every joint changes by -h, 0 or h); an edge is kept when its straight
segment is certified by the bubble bound (Quinlan & Khatib 1993; ``elastic.planners.certify``)

    sum_k R_k |dq_k| < rho_a + rho_b          (rho = clearance - margin at the two vertices),

bisected to ``EDGE_DEPTH`` levels where the bound alone fails (:func:`segments_free`); a verdict
is computed once per torus cell and offset, when the search first needs it (lazily). Start and
goals join the ``4^n`` block of window vertices around them by certified segments, and each other
by the direct line. The search is breadth first, layer by layer in numpy, so it finds a path
whenever one exists in this graph (complete at the resolution among paths in the window); the
path has the fewest edges, not the least length (the caller shortcuts it).
"""

from __future__ import annotations

import itertools
import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from elastic.errors import PlanningError
from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Scene
from elastic.planners.certify import bubble_bound
from elastic.planners.cspace_chain import MAX_CELLS, chain_clearance
from elastic.planners.grid_search import (
    EDGE_DEPTH,
    SHORTCUT_CANDIDATES,
    SHORTCUT_DEPTH,
    WINDOW_MARGIN,
    Clearance,
)
from elastic.planners.grid_search import segments_free_by as segments_free

MAX_LINKS = 3
"""The most links the grid search plans for (complete at the resolution); beyond, sampling."""

MAX_VERTICES = 20_000_000
"""The most window vertices a search allocates (80 MB of predecessors): a 3-link arm at 5 deg over
two turns of travel has 10.8 million."""


def offsets(n: int) -> NDArray:
    """``(F, n)`` int: the forward neighbour offsets, first non-zero component positive (each
    undirected edge once; ``F = (3^n - 1) / 2``); the backward ones are their negatives."""
    cube = np.array(list(itertools.product((-1, 0, 1), repeat=n)), dtype=np.int64)
    nz = cube != 0
    first = cube[np.arange(len(cube)), np.argmax(nz, axis=1)]
    return cube[nz.any(axis=1) & (first > 0)]


class Window(NamedTuple):
    """The part of the cover the search runs on: vertex ``u`` (multi-index) is ``(first + u) h``.

    Attributes:
        first: ``(n,)`` int, the grid index of vertex 0 per joint.
        shape: vertices per joint (a limited joint may have none).
        n_cells: torus cells per joint (N).
        step: grid spacing h (rad).
    """

    first: NDArray
    shape: tuple[int, ...]
    n_cells: int
    step: float

    @property
    def size(self) -> int:
        """The number of vertices."""
        return int(np.prod(self.shape))

    def multi(self, ids: NDArray) -> NDArray:
        """``(n, K)`` multi-indices of vertices ``ids``."""
        idx = np.unravel_index(np.asarray(ids, dtype=np.int64), self.shape)
        return np.array(idx, dtype=np.int64).reshape(len(self.shape), len(ids))

    def configs(self, ids: NDArray) -> NDArray:
        """``(K, n)`` the configurations (rad) of vertices ``ids``."""
        return (self.multi(ids).T + self.first) * self.step

    def cells(self, idx: NDArray) -> NDArray:
        """``(K,)`` flat torus cells of multi-indices ``idx (n, K)`` (their clearance's index)."""
        grid = np.mod(idx + self.first[:, None], self.n_cells)
        return np.ravel_multi_index(tuple(grid), (self.n_cells,) * len(self.shape))

    def around(self, q: NDArray) -> NDArray:
        """Ids of the ``4^n`` block of vertices around ``q (n,)`` that lie in the window."""
        base = np.floor(q / self.step).astype(np.int64) - 1 - self.first
        block = base[:, None] + np.array(list(itertools.product(range(4), repeat=len(q)))).T
        inside = np.all((block >= 0) & (block < np.array(self.shape)[:, None]), axis=0)
        return np.ravel_multi_index(tuple(block[:, inside]), self.shape).astype(np.int64)


def window(arm: PlanarArm, start: NDArray, goals: list[NDArray], n_cells: int) -> Window:
    """The window spanning ``start`` and ``goals`` with ``WINDOW_MARGIN`` (and the connector
    blocks) to spare, cut to the limits of limited joints."""
    step = 2 * math.pi / n_cells
    pts = np.vstack((start, *goals))
    spare = WINDOW_MARGIN + 2 * step
    first = np.floor((pts.min(axis=0) - spare) / step).astype(np.int64)
    last = np.ceil((pts.max(axis=0) + spare) / step).astype(np.int64)
    lower, upper = (arm.lower, arm.upper)
    with np.errstate(invalid="ignore"):
        lo_idx = np.ceil(lower / step - 1e-9)
        hi_idx = np.floor(upper / step + 1e-9)
    lo_ok = np.isfinite(lower)
    hi_ok = np.isfinite(upper)
    first = np.where(lo_ok, np.maximum(first, np.where(lo_ok, lo_idx, 0).astype(np.int64)), first)
    last = np.where(hi_ok, np.minimum(last, np.where(hi_ok, hi_idx, 0).astype(np.int64)), last)
    # a grid value rounded inside a limit by 1e-9 h must not leave it: step inward
    first = np.where(lo_ok & (first * step < lower), first + 1, first)
    last = np.where(hi_ok & (last * step > upper), last - 1, last)
    shape = tuple(int(x) for x in np.maximum(last - first + 1, 0))
    return Window(first, shape, n_cells, step)


def fits(arm: PlanarArm, start: NDArray, goals: list[NDArray], n_cells: int) -> bool:
    """The grid search can plan this query: at most ``MAX_LINKS`` links, ``N^n <=
    MAX_CELLS`` cells and at most ``MAX_VERTICES`` window vertices."""
    if arm.n > MAX_LINKS or n_cells**arm.n > MAX_CELLS:
        return False
    return window(arm, start, goals, n_cells).size <= MAX_VERTICES


class _Edges:
    """Lazily certified grid edges, one verdict per torus cell and forward offset."""

    def __init__(
        self, arm: PlanarArm, clearance: Clearance, rho: NDArray, win: Window, margin: float
    ):
        self.clearance, self.reach, self.margin = clearance, arm.reach, margin
        self.rho, self.win = rho.ravel(), win
        self.forward = offsets(arm.n)
        self.verdict = np.full((self.rho.size, len(self.forward)), -1, dtype=np.int8)
        self.bound = np.array([float(bubble_bound(arm, d * win.step)) for d in self.forward])

    def free(self, idx: NDArray, o: int) -> NDArray:
        """``(K,)`` bool: the forward edge ``o`` from the window multi-indices ``idx (n, K)``."""
        win = self.win
        cells = win.cells(idx)
        todo = self.verdict[cells, o] < 0
        if todo.any():
            new, first = np.unique(cells[todo], return_index=True)
            sub = idx[:, np.flatnonzero(todo)[first]]
            d = self.forward[o][:, None]
            ra, rb = self.rho[new], self.rho[win.cells(sub + d)]
            ok = (ra > 0) & (rb > 0) & (self.bound[o] < ra + rb)
            unsure = np.flatnonzero((ra > 0) & (rb > 0) & ~ok)
            if unsure.size:
                qa = (sub[:, unsure].T + win.first) * win.step
                ok[unsure] = segments_free(
                    self.clearance, self.reach, qa, qa + self.forward[o] * win.step,
                    ra[unsure], rb[unsure], self.margin, EDGE_DEPTH,
                )  # fmt: skip
            self.verdict[new, o] = ok
        return self.verdict[cells, o] == 1


def _connectors(
    ctx: tuple[Clearance, NDArray, float], q: NDArray, rho_q: float, rho: NDArray, win: Window
) -> tuple[NDArray, NDArray]:
    """Certified segments from ``q`` to the window block around it: ``(ids, lengths)``."""
    clearance, reach, margin = ctx
    ids = win.around(q)
    if not ids.size:
        return ids, np.zeros(0)
    qb = win.configs(ids)
    ra = np.full(len(ids), rho_q)
    rb = rho.ravel()[win.cells(win.multi(ids))]
    ok = segments_free(
        clearance, reach, np.broadcast_to(q, qb.shape), qb, ra, rb, margin, EDGE_DEPTH
    )
    return ids[ok], np.maximum(np.linalg.norm(qb - q, axis=1)[ok], 1e-12)


def grid_search_nd(
    arm: PlanarArm,
    scene: Scene,
    start: NDArray,
    goals: list[NDArray],
    margin: float,
    resolution_deg: float,
) -> tuple[NDArray, int]:
    """A certified grid path from ``start`` to one of ``goals`` (the fewest edges; module doc).

    Args:
        start: ``(n,)``; goals: ``(n,)`` collision-free configurations within the limits, each
            reached as given.

    Returns:
        ``(rows (K, n), g)``: from ``start`` exactly to ``goals[g]`` exactly.

    Raises:
        PlanningError: no certified path in the grid graph.
    """
    n_cells = round(360.0 / resolution_deg)
    win = window(arm, start, goals, n_cells)
    rho = chain_clearance(arm, scene, n_cells) - margin

    def clearance(q: NDArray) -> NDArray:
        return scene.clearance(arm, q)

    ctx = (clearance, arm.reach, margin)
    ends = clearance(np.vstack((start, *goals))) - margin
    for g, goal in enumerate(goals):  # the direct line first: the shortest path there is
        pair = (start[None], goal[None], ends[:1], ends[g + 1 : g + 2])
        if segments_free(clearance, arm.reach, *pair, margin, EDGE_DEPTH)[0]:
            return np.vstack((start, goal)), g
    start_ids, _ = _connectors(ctx, start, float(ends[0]), rho, win)
    goal_ids, goal_of, goal_len = [], [], []
    for g, goal in enumerate(goals):
        ids, lens = _connectors(ctx, goal, float(ends[g + 1]), rho, win)
        goal_ids.append(ids)
        goal_of.append(np.full(len(ids), g))
        goal_len.append(lens)
    conn = (np.concatenate(goal_ids), np.concatenate(goal_of), np.concatenate(goal_len))
    chain, g = _bfs(_Edges(arm, clearance, rho, win, margin), win, start_ids, conn)
    if g < 0:
        raise PlanningError(
            f"no path at resolution {resolution_deg:g} deg ({n_cells}^{arm.n} grid, margin "
            f"{margin:g}): the goal is not connected to the start through certified free grid "
            "edges"
        )
    return np.vstack((start, win.configs(chain).reshape(-1, arm.n), goals[g])), g


def _bfs(
    edges: _Edges, win: Window, start_ids: NDArray, conn: tuple[NDArray, NDArray, NDArray]
) -> tuple[NDArray, int]:
    """Layer-by-layer breadth-first search from the start's connectors to a goal connector.

    Returns ``(vertex ids start to goal, goal index)``, goal index -1 when none is reached.
    """
    conn_ids, conn_goal, conn_len = conn
    if not (start_ids.size and conn_ids.size):
        return np.zeros(0, dtype=np.int64), -1
    pred = np.full(win.size, -2, dtype=np.int64)  # -2 unseen, -1 a start connector
    pred[start_ids] = -1
    frontier = np.unique(start_ids)
    shape = np.array(win.shape)[:, None]
    forward = edges.forward
    slots = np.concatenate((forward, -forward))
    while frontier.size:
        hit = np.flatnonzero(np.isin(conn_ids, frontier))
        if hit.size:
            c = int(hit[np.argmin(conn_len[hit])])
            chain = [int(conn_ids[c])]
            while pred[chain[-1]] >= 0:
                chain.append(int(pred[chain[-1]]))
            return np.array(chain[::-1], dtype=np.int64), int(conn_goal[c])
        idx = win.multi(frontier)
        layer = []
        for s, d in enumerate(slots):
            nb_idx = idx + d[:, None]
            inside = np.all((nb_idx >= 0) & (nb_idx < shape), axis=0)
            f, nb_idx = frontier[inside], nb_idx[:, inside]
            nb = np.ravel_multi_index(tuple(nb_idx), win.shape)
            fresh = pred[nb] == -2
            f, nb, nb_idx = f[fresh], nb[fresh], nb_idx[:, fresh]
            if not nb.size:
                continue
            o = s % len(forward)
            ok = edges.free(win.multi(f) if s < len(forward) else nb_idx, o)
            pred[nb[ok]] = f[ok]
            layer.append(nb[ok])
        frontier = np.concatenate(layer) if layer else np.zeros(0, dtype=np.int64)
    return np.zeros(0, dtype=np.int64), -1


def shortcut_nd(arm: PlanarArm, scene: Scene, rows: NDArray, margin: float) -> NDArray:
    """:func:`elastic.planners.grid_search.shortcut` for any arm: greedy jumps to the farthest of a
    few
    later rows whose direct segment is certified (:func:`segments_free`, ``Scene.clearance``)."""

    def clearance(q: NDArray) -> NDArray:
        return scene.clearance(arm, q)

    rho = clearance(rows) - margin
    out, i, last = [0], 0, len(rows) - 1
    while i < last:
        cand = np.unique(np.linspace(i + 1, last, SHORTCUT_CANDIDATES).round().astype(int))
        cand = cand[cand > i + 1]
        nxt = i + 1
        if cand.size:
            qa = np.broadcast_to(rows[i], (cand.size, rows.shape[1]))
            ok = segments_free(
                clearance, arm.reach, qa, rows[cand], np.full(cand.size, rho[i]), rho[cand],
                margin, SHORTCUT_DEPTH,
            )  # fmt: skip
            if np.any(ok):
                nxt = int(cand[ok].max())
        out.append(nxt)
        i = nxt
    return rows[out]
