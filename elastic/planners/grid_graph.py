"""The C-space grid graph of an arm of 1 to 3 links: window, neighbours, start and goal links.

A plan must end at the goal as given, not at the goal plus full turns, so the graph lives on the
torus's cover: joint values are real numbers. With ``N = round(360 / resolution_deg)`` cells per
joint and ``h = 2 pi / N``, the vertices are the grid configurations ``(first + u) h`` (``u`` a
multi-index) of a window spanning start and goals with ``WINDOW_MARGIN`` to spare per joint; a
limited joint is an interval, never wrapped: its window holds only the grid values within
``[lower, upper]``. A vertex's clearance is its torus cell's, ``(first + u) mod N``. Edges join
the ``3^n - 1`` neighbours (every joint changes by -h, 0 or h; for 2 links the 8-connected grid),
each kept when its straight segment is certified (:mod:`elastic.planners.segments`), one verdict
per torus cell and forward offset; an edge weighs its joint-space length ``h |d|``. Start and
goals join the ``4^n`` block of window vertices around them by certified segments
(:func:`connections`), and the start each goal by the direct line (:func:`links`).

The search of this graph is :func:`elastic.planners.grid_search.grid_search` (compiled A*,
:mod:`elastic.planners.grid_astar`, or its numpy reference): complete at the resolution among
paths in the window.
"""

from __future__ import annotations

import functools
import itertools
import math
from collections.abc import Callable
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from elastic.errors import PlanningError
from elastic.geometry.arm import PlanarArm
from elastic.planners.cspace_chain import MAX_CELLS

MAX_LINKS = 3
"""The most links the grid search plans for (complete at the resolution); beyond, sampling."""

MAX_VERTICES = 20_000_000
"""The most window vertices a search allocates (160 MB of predecessors): a 3-link arm at 5 deg
over two turns of travel has 10.8 million."""

WINDOW_MARGIN = math.pi
"""How far (rad) the search may go beyond start and goals in each joint."""


@functools.cache
def offsets(n: int) -> NDArray:
    """``(F, n)`` int, read-only: the forward neighbour offsets, first non-zero component
    positive (each undirected edge once; ``F = (3^n - 1) / 2``), in the order of ``product((0,
    1, -1))``: for 2 links ``(0, 1), (1, 0), (1, 1), (1, -1)``. The backward offsets are their
    negatives."""
    cube = np.array(list(itertools.product((0, 1, -1), repeat=n)), dtype=np.int64)
    nz = cube != 0
    first = cube[np.arange(len(cube)), np.argmax(nz, axis=1)]
    out = cube[nz.any(axis=1) & (first > 0)]
    out.setflags(write=False)
    return out


@functools.cache
def _block(n: int) -> NDArray:
    """``(n, 4^n)`` int, read-only: the offsets of a ``4^n`` block, first joint slowest."""
    out = np.array(list(itertools.product(range(4), repeat=n)), dtype=np.int64).T.copy()
    out.setflags(write=False)
    return out


class Window(NamedTuple):
    """The part of the cover the search runs on: vertex ``u`` (multi-index) is ``(first + u) h``.

    Attributes:
        first: ``(n,)`` int, the grid index of vertex 0 per joint.
        shape: vertices per joint (a limited joint may have none); vertex ids are row-major.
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
        return math.prod(self.shape)

    def multi(self, ids: NDArray) -> NDArray:
        """``(n, K)`` multi-indices of vertices ``ids (K,)``."""
        idx = np.unravel_index(np.asarray(ids, dtype=np.int64), self.shape)
        return np.array(idx, dtype=np.int64).reshape(len(self.shape), len(ids))

    def configs(self, ids: NDArray) -> NDArray:
        """``(K, n)`` the configurations (rad) of vertices ``ids``."""
        return (self.multi(ids).T + self.first) * self.step

    def torus(self, idx: NDArray) -> NDArray:
        """``(K,)`` flat torus cells (row-major, base N) of multi-indices ``idx (n, K)``."""
        grid = np.mod(idx + self.first[:, None], self.n_cells)
        return np.ravel_multi_index(tuple(grid), (self.n_cells,) * len(self.shape))

    def cells(self, ids: NDArray) -> NDArray:
        """``(K,)`` the flat torus cells of vertices ``ids`` (their clearance's index)."""
        return self.torus(self.multi(ids))

    @property
    def strides(self) -> tuple[int, ...]:
        """How far a vertex id moves per unit of each joint's index."""
        return tuple(math.prod(self.shape[k + 1 :]) for k in range(len(self.shape)))

    def around(self, q: NDArray) -> NDArray:
        """Ids ``(<= 4^n,)`` of the ``4^n`` block of vertices around ``q (n,)`` that lie in the
        window (all of them but where a limited joint's window cuts the block)."""
        base = [math.floor(x / self.step) - 1 - int(f) for x, f in zip(q, self.first, strict=True)]
        strides, block = np.array(self.strides), _block(len(base))
        if all(0 <= b and b + 3 < w for b, w in zip(base, self.shape, strict=True)):
            return int(np.dot(strides, base)) + strides @ block
        idx = np.array(base)[:, None] + block
        idx = idx[:, np.all((idx >= 0) & (idx < np.array(self.shape)[:, None]), axis=0)]
        return strides @ idx


def window(arm: PlanarArm, start: NDArray, goals: list[NDArray], n_cells: int) -> Window:
    """The window spanning ``start`` and ``goals`` with ``WINDOW_MARGIN`` (and the connector
    blocks) to spare, cut to the limits of limited joints."""
    step = 2 * math.pi / n_cells
    pts = np.vstack((start, *goals))
    spare = WINDOW_MARGIN + 2 * step
    first = np.floor((pts.min(axis=0) - spare) / step).astype(np.int64)
    last = np.ceil((pts.max(axis=0) + spare) / step).astype(np.int64)
    if not arm.has_limits:
        return Window(first, tuple(int(x) for x in last - first + 1), n_cells, step)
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
    return query_window(arm, start, goals, n_cells) is not None


def query_window(
    arm: PlanarArm, start: NDArray, goals: list[NDArray], n_cells: int
) -> Window | None:
    """The :func:`window` of this query where the grid search can plan it (:func:`fits`), else
    None."""
    if arm.n > MAX_LINKS or n_cells**arm.n > MAX_CELLS:
        return None
    win = window(arm, start, goals, n_cells)
    return win if win.size <= MAX_VERTICES else None


def no_path(resolution_deg: float, n_cells: int, n: int, margin: float) -> PlanningError:
    """The error of a search that finds no path in this graph."""
    return PlanningError(
        f"no path at resolution {resolution_deg:g} deg ({n_cells}^{n} grid, margin {margin:g}): "
        "the goal is not connected to the start through certified free grid edges"
    )


SegmentsFree = Callable[[NDArray, NDArray, NDArray, NDArray], NDArray]
"""``(qa (n,), qb (K, n), rho_a (K,), rho_b (K,)) -> (K,)`` bool: segments certified
(:meth:`elastic.planners.segments.SegmentChecker.free`)."""


def connections(
    q: NDArray,
    rho_q: float,
    win: Window,
    vertex_rho: Callable[[NDArray], NDArray],
    free: SegmentsFree,
) -> tuple[NDArray, NDArray]:
    """Certified segments from ``q (n,)`` to the window block around it: ``(ids, lengths)``.

    ``rho_q`` is q's clearance less the margin, ``vertex_rho`` maps vertex ids to theirs (their
    torus cells' values, as the grid edges see them); a length is ``|q_v - q|`` (rad, > 0).
    """
    ids = win.around(q)
    if not ids.size:
        return ids, np.zeros(0)
    qb = win.configs(ids)
    ok = free(q, qb, np.full(len(ids), rho_q), vertex_rho(ids))
    return ids[ok], np.maximum(np.linalg.norm(qb - q, axis=1)[ok], 1e-12)


class Links(NamedTuple):
    """How start and goals join the grid graph (window vertex ids, lengths in rad).

    Attributes:
        start_ids, start_len: ``(S,)`` the start's certified connectors.
        conn_ids, conn_len, conn_goal: ``(C,)`` the goals' connectors and each one's goal index.
        direct: ``(G,)`` the length of the direct line from the start to each goal, inf where it
            is not certified.
    """

    start_ids: NDArray
    start_len: NDArray
    conn_ids: NDArray
    conn_len: NDArray
    conn_goal: NDArray
    direct: NDArray


def links(
    win: Window,
    start: NDArray,
    goals: list[NDArray],
    ends: NDArray,
    vertex_rho: Callable[[NDArray], NDArray],
    free: SegmentsFree,
) -> Links:
    """The :class:`Links` of ``start`` and ``goals``; ``ends (1 + G,)`` their clearances less the
    margin, ``vertex_rho`` and ``free`` as in :func:`connections` (``free`` with one row of
    ``qa`` per segment): every connector and direct line certified in one batch, the verdicts
    of :func:`connections` and of one ``free`` call per direct line."""
    pts = np.vstack((start, *goals))
    blocks = [win.around(q) for q in pts]
    counts = np.array([len(b) for b in blocks], dtype=np.int64)
    ids = np.concatenate(blocks).astype(np.int64)
    owner = np.repeat(np.arange(len(pts)), counts)
    n_goals = len(goals)
    qb_grid = win.configs(ids)
    qa = np.vstack((pts[owner], np.repeat(pts[:1], n_goals, axis=0)))
    qb = np.vstack((qb_grid, pts[1:]))
    ra = np.concatenate((ends[owner], np.repeat(ends[:1], n_goals)))
    rb = np.concatenate((vertex_rho(ids) if ids.size else np.zeros(0), ends[1:]))
    ok = free(qa, qb, ra, rb)
    conn, direct_ok = ok[: ids.size], ok[ids.size :]
    lengths = np.maximum(np.linalg.norm(qb_grid - pts[owner], axis=1), 1e-12)
    is_start = owner == 0
    direct = [
        float(np.linalg.norm(goal - start)) if direct_ok[g] else np.inf
        for g, goal in enumerate(goals)
    ]
    start_ok = conn & is_start
    goal_ok = conn & ~is_start
    return Links(
        ids[start_ok],
        lengths[start_ok].astype(float),
        ids[goal_ok],
        lengths[goal_ok].astype(float),
        owner[goal_ok] - 1,
        np.array(direct, dtype=float),
    )
