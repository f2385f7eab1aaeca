"""Shortest-path search on the toroidal C-space grid of a 2-link arm, complete at the resolution.

Vertices are the grid configurations ``(i h, k h)``, ``h = 2 pi / N``; edges join 8-connected
neighbours with wrap-around. An edge is kept only when its straight joint-space segment is
certified collision-free: first by the bubble bound (Quinlan & Khatib 1993; ``elastic.certify``)

    sum_k R_k |dq_k| < rho_a + rho_b          (rho = clearance - margin at the two vertices),

then, for edges between free vertices that fail it, by the same test applied recursively to the
halves (vectorised bisection, :func:`segments_free`, depth ``EDGE_DEPTH``); edges still not proven
free at that depth are dropped. Start and goals are extra vertices joined to the 4 x 4 block of
grid vertices around them (and to each other) by certified segments. The search is Dijkstra
(``scipy.sparse.csgraph``) on a CSR graph weighted by joint-space length, so it finds a path
whenever one exists in this graph ("complete at the resolution").
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from elastic.arm import PlanarArm
from elastic.certify import bubble_bound
from elastic.errors import PlanningError
from elastic.scene import Scene

if TYPE_CHECKING:
    from elastic.cspace import CSpace

TWO_PI = 2.0 * np.pi
EDGE_DEPTH = 6  # bisection depth for grid and connection edges (2^6 pieces at most)
SHORTCUT_CANDIDATES = 24  # rows tried per shortcut jump
SHORTCUT_DEPTH = 8
_NEIGHBOURS = np.array([(0, 1), (1, 0), (1, 1), (1, -1)])  # each undirected edge once


def _wrap(x: NDArray) -> NDArray:
    return np.mod(x + np.pi, TWO_PI) - np.pi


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
    n_seg = len(qa)
    ok = (rho_a > 0) & (rho_b > 0)
    owner = np.flatnonzero(ok)
    qa, qb, ra, rb = qa[owner], qb[owner], rho_a[owner], rho_b[owner]
    unresolved = np.zeros(n_seg, dtype=bool)
    for depth in range(max_depth + 1):
        need = bubble_bound(arm, qb - qa) >= ra + rb
        owner, qa, qb, ra, rb = (x[need] for x in (owner, qa, qb, ra, rb))
        if owner.size == 0:
            break
        if depth == max_depth:
            unresolved[owner] = True
            break
        qm = 0.5 * (qa + qb)
        rm = scene.clearance(arm, qm) - margin
        bad = np.zeros(n_seg, dtype=bool)
        bad[owner[rm <= 0]] = True
        ok &= ~bad
        keep = ~bad[owner]
        owner, qa, qb, ra, rb, qm, rm = (x[keep] for x in (owner, qa, qb, ra, rb, qm, rm))
        owner = np.concatenate((owner, owner))
        qa, qb = np.concatenate((qa, qm)), np.concatenate((qm, qb))
        ra, rb = np.concatenate((ra, rm)), np.concatenate((rm, rb))
    return ok & ~unresolved


def _grid_edges(
    arm: PlanarArm, scene: Scene, rho: NDArray, step: float, margin: float
) -> tuple[NDArray, NDArray, NDArray]:
    """Certified grid edges ``(src, dst, weight)`` between vertex ids ``i N + k``."""
    n = rho.shape[0]
    i, k = np.divmod(np.arange(n * n), n)
    flat = rho.ravel()
    srcs, dsts, ws = [], [], []
    for di, dk in _NEIGHBOURS:
        dst = ((i + di) % n) * n + (k + dk) % n
        both = (flat > 0) & (flat[dst] > 0)
        dq = np.array([di, dk], dtype=float) * step
        by_bound = both & (float(bubble_bound(arm, dq)) < flat + flat[dst])
        unsure = np.flatnonzero(both & ~by_bound)
        if unsure.size:
            qa = np.stack((i[unsure], k[unsure]), axis=-1) * step
            proven = segments_free(
                arm, scene, qa, qa + dq, flat[unsure], flat[dst[unsure]], margin, EDGE_DEPTH
            )
            by_bound[unsure[proven]] = True
        keep = np.flatnonzero(by_bound)
        srcs.append(keep)
        dsts.append(dst[keep])
        ws.append(np.full(keep.size, float(np.hypot(*dq))))
    return np.concatenate(srcs), np.concatenate(dsts), np.concatenate(ws)


def _connections(
    arm: PlanarArm,
    scene: Scene,
    q: NDArray,
    rho_q: float,
    rho: NDArray,
    step: float,
    margin: float,
) -> tuple[NDArray, NDArray]:
    """Certified segments from ``q`` to the 4 x 4 grid vertices around it: ``(ids, lengths)``."""
    n = rho.shape[0]
    base = np.floor(q / step).astype(int) - 1
    offs = np.arange(4)
    ii = np.mod(base[0] + offs, n)[:, None].repeat(4, 1).ravel()
    kk = np.mod(base[1] + offs, n)[None, :].repeat(4, 0).ravel()
    ids = np.unique(ii * n + kk)
    vert = np.stack(np.divmod(ids, n), axis=-1) * step
    qb = q + _wrap(vert - q)
    rho_b = rho.ravel()[ids]
    ok = segments_free(
        arm,
        scene,
        np.broadcast_to(q, qb.shape),
        qb,
        np.full(len(ids), rho_q),
        rho_b,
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
        start: ``(2,)``; goals: ``(2,)`` configurations (all collision-free).

    Returns:
        ``(rows (K, 2), g)``: unwrapped joint-space rows from ``start`` exactly to
        ``goals[g] + 2 pi m`` (consecutive rows never jump by 2 pi), and the index of the goal.

    Raises:
        PlanningError: no certified path in the grid graph.
    """
    assert cspace.clearance is not None
    rho = cspace.clearance - margin
    n, step = rho.shape[0], cspace.step
    src, dst, w = _grid_edges(arm, scene, rho, step, margin)
    s_node = n * n
    rho_s = float(scene.clearance(arm, start)) - margin
    extra_src, extra_dst, extra_w = [], [], []
    ids, lens = _connections(arm, scene, start, rho_s, rho, step, margin)
    extra_src.append(np.full(ids.size, s_node))
    extra_dst.append(ids)
    extra_w.append(lens)
    for g, goal in enumerate(goals):
        rho_g = float(scene.clearance(arm, goal)) - margin
        ids, lens = _connections(arm, scene, goal, rho_g, rho, step, margin)
        extra_src.append(np.full(ids.size, s_node + 1 + g))
        extra_dst.append(ids)
        extra_w.append(lens)
        dq = _wrap(goal - start)
        direct = segments_free(
            arm,
            scene,
            start[None],
            (start + dq)[None],
            np.array([rho_s]),
            np.array([rho_g]),
            margin,
            EDGE_DEPTH,
        )
        if direct[0]:
            extra_src.append(np.array([s_node]))
            extra_dst.append(np.array([s_node + 1 + g]))
            extra_w.append(np.array([max(float(np.linalg.norm(dq)), 1e-12)]))
    src = np.concatenate([src, *extra_src])
    dst = np.concatenate([dst, *extra_dst])
    w = np.concatenate([w, *extra_w])
    size = s_node + 1 + len(goals)
    graph = csr_matrix((w, (src, dst)), shape=(size, size))
    dist, pred = dijkstra(graph, directed=False, indices=s_node, return_predecessors=True)
    goal_nodes = s_node + 1 + np.arange(len(goals))
    g = int(np.argmin(dist[goal_nodes]))
    if not np.isfinite(dist[goal_nodes[g]]):
        raise PlanningError(
            f"no path at resolution {resolution_deg:g} deg ({n}x{n} grid, margin {margin:g}): "
            "the goal is not connected to the start through certified free grid edges"
        )
    chain = [int(goal_nodes[g])]
    while chain[-1] != s_node:
        chain.append(int(pred[chain[-1]]))
    chain.reverse()
    nodes = np.array(chain[1:-1], dtype=int)
    verts = np.stack(np.divmod(nodes, n), axis=-1) * step
    pts = np.vstack((start, verts.reshape(-1, 2), goals[g]))
    rows = start + np.vstack((np.zeros(2), np.cumsum(_wrap(np.diff(pts, axis=0)), axis=0)))
    rows[-1] = goals[g] + TWO_PI * np.round((rows[-1] - goals[g]) / TWO_PI)
    return rows, g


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
