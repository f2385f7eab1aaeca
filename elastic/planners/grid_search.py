"""Shortest-path search on the C-space grid of a 2-link arm, complete at the resolution.

A plan must end at the goal as given, not at the goal plus full turns, so the search runs on the
torus's cover: joint values are real numbers, not angles modulo 2 pi. Vertices are the grid
configurations ``(a_1 h, a_2 h)`` (integers ``a``, ``h = 2 pi / N``) inside a window that spans
start and goals with ``WINDOW_MARGIN`` to spare on each side per joint; a vertex's clearance is
that of its torus cell ``(a_1 mod N, a_2 mod N)``. Edges join 8-connected neighbours. An edge is
kept only when its straight joint-space segment is certified collision-free: first by the bubble
bound (Quinlan & Khatib 1993; ``elastic.planners.certify``)

    sum_k R_k |dq_k| < rho_a + rho_b          (rho = clearance - margin at the two vertices),

then, for edges between free vertices that fail it, by the same test applied recursively to the
halves (vectorised bisection, :func:`segments_free`, depth ``EDGE_DEPTH``); edges still not proven
free at that depth are dropped. Edges are certified once per torus cell and repeated over the
window. Start and goals are extra vertices joined to the 4 x 4 block of grid vertices around them
(and to each other) by certified segments. The CSR graph is built with numpy (8 neighbour slots
per vertex, weights = joint-space lengths). A breadth-first search
(``scipy.sparse.csgraph.breadth_first_order``) decides reachability, so the search finds a path
whenever one exists in this graph ("complete at the resolution" among paths that stay in the
window); its path's length then limits the radius of ``scipy.sparse.csgraph.dijkstra``, which
returns the shortest one.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import breadth_first_order, dijkstra

from elastic.errors import PlanningError
from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Scene
from elastic.planners.certify import bubble_bound

if TYPE_CHECKING:
    from elastic.planners.cspace_grid import CSpace

EDGE_DEPTH = 6  # bisection depth for grid and connection edges (2^6 pieces at most)
SHORTCUT_CANDIDATES = 24  # rows tried per shortcut jump
SHORTCUT_DEPTH = 8
WINDOW_MARGIN = math.pi  # rad the search may go beyond start and goals in each joint
Clearance = Callable[[NDArray], NDArray]
"""A batched clearance: configurations ``(K, n)`` -> ``(K,)`` (length units)."""
_NEIGHBOURS = np.array([(0, 1), (1, 0), (1, 1), (1, -1)])  # each undirected edge once
_SLOTS = np.concatenate((_NEIGHBOURS, -_NEIGHBOURS))  # forward then backward neighbours


def segments_free(
    arm: PlanarArm,
    scene: Scene,
    qa: NDArray,
    qb: NDArray,
    rho_a: NDArray,
    rho_b: NDArray,
    margin: float,
    max_depth: int,
) -> NDArray:
    """``(E,)`` bool: each straight segment ``qa[e] -> qb[e]`` is proven free by the bubble bound.

    A batch version of ``certify_path``'s bisection with one verdict per independent segment.
    ``rho_a``, ``rho_b`` are the clearances minus ``margin`` at the end points (must be > 0 for a
    segment to pass). A segment fails if a midpoint has ``rho <= 0`` or if it is not proven within
    ``max_depth`` halvings.
    """
    # the rows are the planner's own: no validation per round
    clearance = scene.kernel(arm).clearance
    return segments_free_by(clearance, arm.reach, qa, qb, rho_a, rho_b, margin, max_depth)


def segments_free_by(
    clearance: Clearance,
    reach: NDArray,
    qa: NDArray,
    qb: NDArray,
    rho_a: NDArray,
    rho_b: NDArray,
    margin: float,
    max_depth: int,
) -> NDArray:
    """``(E,)`` bool: each segment ``qa[e] -> qb[e]`` proven free by the bubble bound.

    :func:`segments_free` with the clearance given as a function ``(K, n) -> (K,)`` and ``reach``
    the arm's (:attr:`PlanarArm.reach`), for any arm (the n-link grid uses it): rho are the
    clearances minus ``margin`` at the ends (> 0 to pass); pieces failing ``sum_k R_k |dq_k| < rho_a
    + rho_b`` are halved up to ``max_depth`` times, a midpoint with rho <= 0 (or NaN) fails.
    """
    n_seg = len(qa)
    ok = (rho_a > 0) & (rho_b > 0)
    owner = np.flatnonzero(ok)
    qa, qb, ra, rb = qa[owner], qb[owner], rho_a[owner], rho_b[owner]
    unresolved = np.zeros(n_seg, dtype=bool)
    for depth in range(max_depth + 1):
        need = np.abs(qb - qa) @ reach >= ra + rb
        owner, qa, qb, ra, rb = (x[need] for x in (owner, qa, qb, ra, rb))
        if owner.size == 0:
            break
        if depth == max_depth:
            unresolved[owner] = True
            break
        qm = 0.5 * (qa + qb)
        rm = clearance(qm) - margin
        bad = np.zeros(n_seg, dtype=bool)
        bad[owner[~(rm > 0)]] = True  # NaN counts as collision
        ok &= ~bad
        keep = ~bad[owner]
        owner, qa, qb, ra, rb, qm, rm = (x[keep] for x in (owner, qa, qb, ra, rb, qm, rm))
        owner = np.concatenate((owner, owner))
        qa, qb = np.concatenate((qa, qm)), np.concatenate((qm, qb))
        ra, rb = np.concatenate((ra, rm)), np.concatenate((rm, rb))
    return ok & ~unresolved


def _grid_edges(arm: PlanarArm, scene: Scene, rho: NDArray, step: float, margin: float) -> NDArray:
    """``(N, N, 4)`` bool: the edge from vertex ``(i, k)`` along ``_NEIGHBOURS[o]`` is certified."""
    n = rho.shape[0]
    ok = np.zeros((n, n, len(_NEIGHBOURS)), dtype=bool)
    free = rho > 0
    for o, (di, dk) in enumerate(_NEIGHBOURS):
        rho_b = np.roll(rho, (-di, -dk), axis=(0, 1))  # rho at ((i + di) % N, (k + dk) % N)
        dq = np.array([di, dk], dtype=float) * step
        both = free & (rho_b > 0)
        by_bound = both & (float(bubble_bound(arm, dq)) < rho + rho_b)
        unsure = np.flatnonzero(both & ~by_bound)
        if unsure.size:
            qa = np.stack(np.divmod(unsure, n), axis=-1) * step
            proven = segments_free(
                arm,
                scene,
                qa,
                qa + dq,
                rho.ravel()[unsure],
                rho_b.ravel()[unsure],
                margin,
                EDGE_DEPTH,
            )
            by_bound.ravel()[unsure[proven]] = True
        ok[..., o] = by_bound
    return ok


class Window(NamedTuple):
    """The part of the cover the search runs on: grid values ``(first + (u, w)) h``.

    Attributes:
        first: ``(2,)`` int, the grid index ``a`` of vertex ``(0, 0)`` per joint.
        shape: ``(W1, W2)`` vertices per joint; vertex ``(u, w)`` has id ``u W2 + w``.
        n: torus cells per joint (N).
        step: grid spacing h (rad).
    """

    first: NDArray
    shape: tuple[int, int]
    n: int
    step: float

    @property
    def size(self) -> int:
        """The number of vertices, ``W1 W2``."""
        return self.shape[0] * self.shape[1]

    def configs(self, ids: NDArray) -> NDArray:
        """``(K, 2)`` the configurations (rad) of vertices ``ids``."""
        u, w = np.divmod(ids, self.shape[1])
        return (np.stack((u, w), axis=-1) + self.first) * self.step

    def cells(self, ids: NDArray) -> NDArray:
        """``(K,)`` the torus cells ``i N + k`` of vertices ``ids`` (their clearance's index)."""
        u, w = np.divmod(ids, self.shape[1])
        return np.mod(u + self.first[0], self.n) * self.n + np.mod(w + self.first[1], self.n)

    def around(self, q: NDArray) -> NDArray:
        """``(16,)`` ids of the 4 x 4 block of vertices around ``q (2,)`` (inside the window)."""
        base = np.floor(q / self.step).astype(int) - 1 - self.first
        offs = np.arange(4)
        return ((base[0] + offs)[:, None] * self.shape[1] + (base[1] + offs)[None, :]).ravel()


def window(start: NDArray, goals: list[NDArray], n: int) -> Window:
    """The window spanning ``start`` and ``goals`` with ``WINDOW_MARGIN`` (and the 4 x 4 blocks)."""
    step = 2 * math.pi / n
    pts = np.vstack((start, *goals))
    spare = WINDOW_MARGIN + 2 * step
    first = np.floor((pts.min(axis=0) - spare) / step).astype(int)
    last = np.ceil((pts.max(axis=0) + spare) / step).astype(int)
    w1, w2 = (int(x) for x in last - first + 1)
    return Window(first, (w1, w2), n, step)


def _window_edges(ok: NDArray, win: Window) -> NDArray:
    """``(W1 W2, 8)`` bool: the torus edges ``ok (N, N, 4)`` at every window vertex, forward and
    backward along ``_SLOTS``, without the edges leaving the window."""
    w1, w2 = win.shape
    u, w = np.arange(w1)[:, None], np.arange(w2)[None, :]
    i, k = np.mod(u + win.first[0], win.n), np.mod(w + win.first[1], win.n)
    mask = np.zeros((w1, w2, len(_SLOTS)), dtype=bool)
    for s, (du, dw) in enumerate(_SLOTS):
        inside = (0 <= u + du) & (u + du < w1) & (0 <= w + dw) & (w + dw < w2)
        if s < len(_NEIGHBOURS):
            mask[..., s] = inside & ok[i, k, s]
        else:  # the edge from the neighbour (u + du, w + dw) back to (u, w)
            o = s - len(_NEIGHBOURS)
            mask[..., s] = inside & ok[np.mod(i + du, win.n), np.mod(k + dw, win.n), o]
    return mask.reshape(win.size, len(_SLOTS))


def _grid_graph(mask: NDArray, win: Window, start_ids: NDArray, start_w: NDArray) -> csr_matrix:
    """CSR graph of the window's vertices plus a last row for the start node.

    Rows are built directly in vertex order (8 neighbour slots each, invalid ones dropped), so no
    sorting or symmetrisation is needed; the start node only has outgoing edges.
    """
    ids = np.arange(win.size, dtype=np.int64)[:, None]
    nbr = ids + _SLOTS[:, 0] * win.shape[1] + _SLOTS[:, 1]  # (W1 W2, 8)
    weight = np.broadcast_to(np.hypot(_SLOTS[:, 0], _SLOTS[:, 1]) * win.step, nbr.shape)
    counts = np.append(np.count_nonzero(mask, axis=1), start_ids.size)
    indptr = np.concatenate(([0], np.cumsum(counts)))
    indices = np.concatenate((nbr[mask], start_ids))
    data = np.concatenate((weight[mask], start_w))
    return csr_matrix((data, indices, indptr), shape=(win.size + 1, win.size + 1))


def _connections(
    arm: PlanarArm,
    scene: Scene,
    q: NDArray,
    rho_q: float,
    rho: NDArray,
    win: Window,
    margin: float,
) -> tuple[NDArray, NDArray]:
    """Certified segments from ``q`` to the 4 x 4 window vertices around it: ``(ids, lengths)``."""
    ids = win.around(q)
    qb = win.configs(ids)
    ok = segments_free(
        arm,
        scene,
        np.broadcast_to(q, qb.shape),
        qb,
        np.full(len(ids), rho_q),
        rho.ravel()[win.cells(ids)],
        margin,
        EDGE_DEPTH,
    )
    return ids[ok], np.maximum(np.linalg.norm(qb - q, axis=1)[ok], 1e-12)


def grid_search(
    arm: PlanarArm,
    scene: Scene,
    cspace: CSpace,
    start: NDArray,
    goals: list[NDArray],
    margin: float,
    resolution_deg: float,
) -> tuple[NDArray, int]:
    """Shortest certified grid path from ``start`` to the nearest of ``goals``.

    Args:
        cspace: the grid with its clearance (``with_clearance=True``).
        start: ``(2,)``; goals: ``(2,)`` configurations (all collision-free), each reached as
            given (rad, any real values: a goal a full turn away is a full turn of motion).

    Returns:
        ``(rows (K, 2), g)``: joint-space rows from ``start`` exactly to ``goals[g]`` exactly, and
        the index of the goal.

    Raises:
        PlanningError: no certified path in the grid graph.
    """
    assert cspace.clearance is not None
    rho = cspace.clearance - margin
    win = window(start, goals, rho.shape[0])
    rho_s = float(scene.clearance(arm, start)) - margin
    start_ids, start_w = _connections(arm, scene, start, rho_s, rho, win, margin)
    mask = _window_edges(_grid_edges(arm, scene, rho, win.step, margin), win)
    graph = _grid_graph(mask, win, start_ids, start_w)

    links = [_goal_link(arm, scene, start, rho_s, g, rho, win, margin) for g in goals]
    found = _distances(graph, win, links, start_ids, start_w)
    if found is None:
        n = win.n
        raise PlanningError(
            f"no path at resolution {resolution_deg:g} deg ({n}x{n} grid, margin {margin:g}): "
            "the goal is not connected to the start through certified free grid edges"
        )
    g, vertices = _best_path(found, links, win)
    return np.vstack((start, win.configs(vertices).reshape(-1, 2), goals[g])), g


GoalLink = tuple[NDArray, NDArray, float]
"""A goal's window vertex ids, the lengths of its segments to them, and the length of the direct
line from the start (inf when that line is not certified)."""


def _goal_link(
    arm: PlanarArm,
    scene: Scene,
    start: NDArray,
    rho_s: float,
    goal: NDArray,
    rho: NDArray,
    win: Window,
    margin: float,
) -> GoalLink:
    """How ``goal`` joins the graph: its certified segments to the window, and the direct line."""
    rho_g = float(scene.clearance(arm, goal)) - margin
    ids, lens = _connections(arm, scene, goal, rho_g, rho, win, margin)
    pair = (start[None], goal[None], np.array([rho_s]), np.array([rho_g]))
    direct = segments_free(arm, scene, *pair, margin, EDGE_DEPTH)[0]
    return ids, lens, float(np.linalg.norm(goal - start)) if direct else np.inf


def _best_path(
    found: tuple[NDArray, NDArray], links: list[GoalLink], win: Window
) -> tuple[int, NDArray]:
    """``(goal index, window vertex ids start to goal)`` of the shortest path (none: direct)."""
    dist, pred = found
    best = (np.inf, -1, -1)  # (length, goal index, last grid vertex or -1 for the direct line)
    for g, (ids, lens, direct) in enumerate(links):
        if direct < best[0]:
            best = (direct, g, -1)
        if ids.size:
            total = dist[ids] + lens
            j = int(np.argmin(total))
            if total[j] < best[0]:
                best = (float(total[j]), g, int(ids[j]))
    _, g, last = best
    assert g >= 0
    chain = []
    while last >= 0 and last != win.size:  # the start node's id is win.size
        chain.append(last)
        last = int(pred[last])
    return g, np.array(chain[::-1], dtype=np.int64)


def _distances(
    graph: csr_matrix,
    win: Window,
    links: list[GoalLink],
    start_ids: NDArray,
    start_w: NDArray,
) -> tuple[NDArray, NDArray] | None:
    """Dijkstra's distances and predecessors from the start node, or None when no goal is reached.

    Reachability by breadth-first search (cheap); a reached goal connector's breadth-first path
    length bounds Dijkstra's search radius.
    """
    s_node = win.size
    order, bfs_pred = breadth_first_order(graph, s_node, directed=True, return_predecessors=True)
    reached = np.zeros(win.size + 1, dtype=bool)
    reached[order] = True
    first = dict(zip(start_ids.tolist(), start_w.tolist(), strict=True))
    bound = np.inf
    for ids, lens, direct in links:
        bound = min(bound, direct)
        hit = np.flatnonzero(reached[ids])
        if hit.size:  # any one reached connector gives a finite upper bound
            v = int(ids[hit[0]])
            bound = min(bound, _chain_length(bfs_pred, v, s_node, win, first) + lens[hit[0]])
    if not np.isfinite(bound):
        return None
    dist, pred = dijkstra(
        graph, directed=True, indices=s_node, return_predecessors=True, limit=bound * (1 + 1e-9)
    )
    return dist, pred


def _chain_length(
    pred: NDArray, v: int, source: int, win: Window, first: dict[int, float]
) -> float:
    """Joint-space length of the predecessor chain from window vertex ``v`` back to ``source``.

    ``first`` maps the source's neighbours to the lengths of their connection edges.
    """
    chain = [v]
    while int(pred[chain[-1]]) != source:
        chain.append(int(pred[chain[-1]]))
    uw = np.stack(np.divmod(np.array(chain), win.shape[1]), axis=-1)
    d = np.diff(uw, axis=0)
    return float(np.sum(np.hypot(d[:, 0], d[:, 1]))) * win.step + first[chain[-1]]


def shortcut(arm: PlanarArm, scene: Scene, rows: NDArray, margin: float) -> NDArray:
    """Greedy shortcutting: from row i jump to the farthest of a few later rows reachable directly.

    Candidates are ``SHORTCUT_CANDIDATES`` rows spread over the rest of the path (always including
    the last); each jump is certified with :func:`segments_free`. The first and last rows are kept.
    """
    rho = scene.clearance(arm, rows) - margin
    out = [0]
    i = 0
    last = len(rows) - 1
    while i < last:
        cand = np.unique(np.linspace(i + 1, last, SHORTCUT_CANDIDATES).round().astype(int))
        cand = cand[cand > i + 1]
        nxt = i + 1
        if cand.size:
            ok = segments_free(
                arm,
                scene,
                np.broadcast_to(rows[i], (cand.size, rows.shape[1])),
                rows[cand],
                np.full(cand.size, rho[i]),
                rho[cand],
                margin,
                SHORTCUT_DEPTH,
            )
            if np.any(ok):
                nxt = int(cand[ok].max())
        out.append(nxt)
        i = nxt
    return rows[out]
