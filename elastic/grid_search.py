"""Shortest-path search on the toroidal C-space grid of a 2-link arm, complete at the resolution.

Vertices are the grid configurations ``(i h, k h)``, ``h = 2 pi / N``; edges join 8-connected
neighbours with wrap-around. An edge is kept only when its straight joint-space segment is
certified collision-free: first by the bubble bound (Quinlan & Khatib 1993; ``elastic.certify``)

    sum_k R_k |dq_k| < rho_a + rho_b          (rho = clearance - margin at the two vertices),

then, for edges between free vertices that fail it, by the same test applied recursively to the
halves (vectorised bisection, :func:`segments_free`, depth ``EDGE_DEPTH``); edges still not proven
free at that depth are dropped. Start and goals are extra vertices joined to the 4 x 4 block of
grid vertices around them (and to each other) by certified segments. The CSR graph is built with
numpy (8 neighbour slots per vertex, weights = joint-space lengths). A breadth-first search
(``scipy.sparse.csgraph.breadth_first_order``) decides reachability, so the search finds a path
whenever one exists in this graph ("complete at the resolution"); its path's length then limits
the radius of ``scipy.sparse.csgraph.dijkstra``, which returns the shortest one.
"""

from __future__ import annotations

from functools import lru_cache
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import breadth_first_order, dijkstra

from elastic.angles import TWO_PI, wrap_angle
from elastic.arm import PlanarArm
from elastic.certify import bubble_bound
from elastic.errors import PlanningError
from elastic.scene import Scene

if TYPE_CHECKING:
    from elastic.cspace_grid import CSpace

EDGE_DEPTH = 6  # bisection depth for grid and connection edges (2^6 pieces at most)
SHORTCUT_CANDIDATES = 24  # rows tried per shortcut jump
SHORTCUT_DEPTH = 8
_NEIGHBOURS = np.array([(0, 1), (1, 0), (1, 1), (1, -1)])  # each undirected edge once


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
    kernel = scene.kernel(arm)  # the rows are the planner's own: no validation per round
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
        rm = kernel.clearance(qm) - margin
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


def _grid_graph(ok: NDArray, step: float, start_ids: NDArray, start_w: NDArray) -> csr_matrix:
    """Symmetric CSR graph of the grid (vertex ``i N + k``) plus a last row for the start node.

    Rows are built directly in vertex order (8 neighbour slots each, invalid ones dropped), so no
    sorting or symmetrisation is needed; the start node only has outgoing edges.
    """
    n = ok.shape[0]
    back = np.stack(
        [np.roll(ok[..., o], tuple(_NEIGHBOURS[o]), axis=(0, 1)) for o in range(len(_NEIGHBOURS))],
        axis=-1,
    )  # back[i, k, o]: the edge from (i - di, k - dk) along o is certified
    mask = np.concatenate((ok, back), axis=-1).reshape(n * n, 2 * len(_NEIGHBOURS))
    nbr, weight = _slots(n)
    counts = np.append(np.count_nonzero(mask, axis=1), start_ids.size)
    indptr = np.concatenate(([0], np.cumsum(counts)))
    indices = np.concatenate((nbr[mask], start_ids))
    data = np.concatenate((weight[mask] * step, start_w))
    return csr_matrix((data, indices, indptr), shape=(n * n + 1, n * n + 1))


@lru_cache(maxsize=4)
def _slots(n: int) -> tuple[NDArray, NDArray]:
    """``(neighbour ids, lengths in grid steps)``, each ``(N^2, 8)``: forward then backward."""
    ids = np.arange(n * n, dtype=np.int32).reshape(n, n)
    offsets = np.concatenate((_NEIGHBOURS, -_NEIGHBOURS))
    nbr = np.stack([np.roll(ids, (-di, -dk), axis=(0, 1)) for di, dk in offsets], axis=-1)
    weight = np.tile(np.hypot(offsets[:, 0], offsets[:, 1]), (n * n, 1))
    for arr in (nbr, weight):
        arr.setflags(write=False)
    return nbr.reshape(n * n, len(offsets)), weight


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
    qb = q + wrap_angle(vert - q)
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
    s_node = n * n
    rho_s = float(scene.clearance(arm, start)) - margin
    start_ids, start_w = _connections(arm, scene, start, rho_s, rho, step, margin)
    graph = _grid_graph(_grid_edges(arm, scene, rho, step, margin), step, start_ids, start_w)

    # Each goal: (vertex ids it connects to, their lengths, length of the direct line or inf).
    links = []
    for goal in goals:
        rho_g = float(scene.clearance(arm, goal)) - margin
        ids, lens = _connections(arm, scene, goal, rho_g, rho, step, margin)
        dq = wrap_angle(goal - start)
        direct = segments_free(
            arm,
            scene,
            start[None],
            (start + dq)[None],
            np.array([rho_s]),
            np.array([rho_g]),
            margin,
            EDGE_DEPTH,
        )[0]
        links.append((ids, lens, float(np.linalg.norm(dq)) if direct else np.inf))

    # Reachability by breadth-first search (cheap); its path length bounds Dijkstra's search.
    order, bfs_pred = breadth_first_order(graph, s_node, directed=True, return_predecessors=True)
    reached = np.zeros(n * n + 1, dtype=bool)
    reached[order] = True
    first = dict(zip(start_ids.tolist(), start_w.tolist(), strict=True))
    bound = np.inf
    for ids, lens, direct in links:
        bound = min(bound, direct)
        hit = np.flatnonzero(reached[ids])
        if hit.size:  # any one reached connector gives a finite upper bound
            v = int(ids[hit[0]])
            bound = min(bound, _chain_length(bfs_pred, v, s_node, n, step, first) + lens[hit[0]])
    if not np.isfinite(bound):
        raise PlanningError(
            f"no path at resolution {resolution_deg:g} deg ({n}x{n} grid, margin {margin:g}): "
            "the goal is not connected to the start through certified free grid edges"
        )
    dist, pred = dijkstra(
        graph, directed=True, indices=s_node, return_predecessors=True, limit=bound * (1 + 1e-9)
    )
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
    while last >= 0 and last != s_node:
        chain.append(last)
        last = int(pred[last])
    nodes = np.array(chain[::-1], dtype=int)
    verts = np.stack(np.divmod(nodes, n), axis=-1) * step
    pts = np.vstack((start, verts.reshape(-1, 2), goals[g]))
    rows = start + np.vstack((np.zeros(2), np.cumsum(wrap_angle(np.diff(pts, axis=0)), axis=0)))
    rows[-1] = goals[g] + TWO_PI * np.round((rows[-1] - goals[g]) / TWO_PI)
    return rows, g


def _chain_length(
    pred: NDArray, v: int, source: int, n: int, step: float, first: dict[int, float]
) -> float:
    """Joint-space length of the predecessor chain from grid vertex ``v`` back to ``source``.

    ``first`` maps the source's neighbours to the lengths of their connection edges.
    """
    chain = [v]
    while int(pred[chain[-1]]) != source:
        chain.append(int(pred[chain[-1]]))
    ij = np.stack(np.divmod(np.array(chain), n), axis=-1)
    d = np.abs(np.diff(ij, axis=0))
    d = np.minimum(d, n - d)
    return float(np.sum(np.hypot(d[:, 0], d[:, 1]))) * step + first[chain[-1]]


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
