"""Compiled A* on the grid graph of :mod:`elastic.planners.grid_search` (numba; see
:mod:`elastic.jit`).

The graph is the reference's, vertex by vertex and edge by edge: a vertex's clearance is that of
:func:`elastic.planners.cspace_grid.cspace_grid`, the capsule-disc and capsule-polygon distances
of :mod:`elastic.geometry.distance_kernels` (the same operations in the same order as the numpy
reference ``cspace_grid`` calls); an edge is certified by the bubble bound and then by the
bisection of :func:`elastic.planners.grid_search.segments_free` with the midpoints' clearance
computed as :meth:`elastic.geometry.clearance.ClearanceKernel.clearance` does. Only the vertices
and edges the search reaches are evaluated (lazily, cached per torus cell), instead of the whole
grid.

A* (Hart, Nilsson & Raphael 1968) with the octile distance to the nearest goal as heuristic
(less a slack for the goals' straight connectors): every grid edge weighs the length of its
move, so h is consistent along them and admissible, and the first time the target is taken
from the queue its distance is the shortest in the graph, the length Dijkstra finds; the path
may differ from Dijkstra's among paths of equal length.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from elastic.geometry.distance_kernels import point_segment, segment_polygon, segment_polygon_sat

_njit = numba.njit(cache=True, nogil=True, error_model="numpy")  # IEEE division

_STACK = 64  # bisection pieces pending at once (max_depth + 1 suffices)
_SQRT2_1 = math.sqrt(2.0) - 1.0


@_njit
def cell_rho(i, k, u, centers, radii, l1, l2, link_radius, margin, sat):
    """Clearance minus margin of torus cell ``(i, k)``: ``cspace_grid``'s, the distances of
    :mod:`elastic.geometry.distance_kernels` to the discs and the polygons of ``sat``."""
    u0, u1 = u[i, 0], u[i, 1]
    n = u.shape[0]
    j2 = (i + k) % n
    c0, s0 = u[j2, 0], u[j2, 1]
    e0, e1 = l1 * u0, l1 * u1
    f0, f1 = l2 * c0, l2 * s0
    inv1, inv2 = 1.0 / (l1 * l1), 1.0 / (l2 * l2)
    best1 = np.inf
    best2 = np.inf
    for j in range(radii.shape[0]):
        v0, v1 = centers[j, 0], centers[j, 1]
        best1 = min(best1, point_segment(v0, v1, 0.0, 0.0, e0, e1, inv1)[0] - radii[j])
        best2 = min(best2, point_segment(v0, v1, e0, e1, f0, f1, inv2)[0] - radii[j])
    best = min(best2, best1)
    root1, root2 = math.sqrt(inv1), math.sqrt(inv2)
    for j in range(sat[0].shape[0]):
        p1 = segment_polygon_sat(j, 0.0, 0.0, e0, e1, inv1, root1, 0.0, 0.0, sat)
        p2 = segment_polygon_sat(j, e0, e1, f0, f1, inv2, root2, 0.0, 0.0, sat)
        best = min(best, min(p2, p1))
    return (best - link_radius) - margin


def config_clearance(q0, q1, lengths, centers, radii, link_radius, sat):
    """Clearance of configuration ``(q0, q1)`` to the discs and the polygons of ``sat``:
    ``ClearanceKernel.clearance``."""
    l0, l1 = lengths[0], lengths[1]
    th1 = q0 + q1
    e0r, e0i = math.cos(q0) * l0, math.sin(q0) * l0
    e1r, e1i = math.cos(th1) * l1, math.sin(th1) * l1
    a1r, a1i = (e0r + e1r) - e1r, (e0i + e1i) - e1i
    inv0, inv1 = 1.0 / (l0 * l0), 1.0 / (l1 * l1)
    best = np.inf
    for j in range(radii.shape[0]):
        cr, ci = centers[j, 0], centers[j, 1]
        d0 = point_segment(cr, ci, 0.0, 0.0, e0r, e0i, inv0)[0]
        d1 = point_segment(cr, ci, a1r, a1i, e1r, e1i, inv1)[0]
        best = min(best, (min(d0, d1) - radii[j]) - link_radius)
    root0, root1 = math.sqrt(inv0), math.sqrt(inv1)
    for j in range(sat[0].shape[0]):
        p0 = segment_polygon_sat(j, 0.0, 0.0, e0r, e0i, inv0, root0, 0.0, 0.0, sat)
        p1 = segment_polygon_sat(j, a1r, a1i, e1r, e1i, inv1, root1, 0.0, 0.0, sat)
        best = min(best, min(p0, p1) - link_radius)
    return best


def _put(stack, j, a0, a1, b0, b1, ra, rb, depth):
    row = stack[j]
    row[0], row[1], row[2], row[3], row[4], row[5], row[6] = a0, a1, b0, b1, ra, rb, depth


def segment_free(qa0, qa1, qb0, qb1, ra, rb, reach, lengths, centers, radii, link_radius, margin,
                 max_depth, stack, sat):  # fmt: skip
    """``segments_free`` for one segment: proven free by the bubble bound within ``max_depth``
    halvings, every midpoint's clearance minus margin > 0 (depth first; the same verdict).

    ``stack`` is scratch space, ``(_STACK, 7)``.
    """
    if not (ra > 0.0 and rb > 0.0):
        return False
    _put(stack, 0, qa0, qa1, qb0, qb1, ra, rb, 0.0)
    top = 1
    while top:
        top -= 1
        row = stack[top]
        a0, a1, b0, b1, r_a, r_b, depth = row[0], row[1], row[2], row[3], row[4], row[5], row[6]
        if abs(b0 - a0) * reach[0] + abs(b1 - a1) * reach[1] < r_a + r_b:
            continue
        if depth >= max_depth:
            return False
        m0, m1 = 0.5 * (a0 + b0), 0.5 * (a1 + b1)
        rm = config_clearance(m0, m1, lengths, centers, radii, link_radius, sat) - margin
        if not rm > 0.0:
            return False
        _put(stack, top, a0, a1, m0, m1, r_a, rm, depth + 1.0)
        _put(stack, top + 1, m0, m1, b0, b1, rm, r_b, depth + 1.0)
        top += 2
    return True


# Each helper twice: a plain kernel, and inlined into the search (a call that passes arrays costs
# atomic reference-count updates per array, more than the arithmetic of a short helper).
_inline = numba.njit(cache=True, nogil=True, inline="always", error_model="numpy")
_put_inline = _inline(_put)
_put = _njit(_put)
config_clearance_inline = _inline(config_clearance)
config_clearance = _njit(config_clearance)
segment_free_inline = _inline(segment_free)
segment_free = _njit(segment_free)


@_njit
def astar(u, centers, radii, sat, lengths, reach, link_radius, margin, max_depth, bounds, dq, slots,
          n, step, first0, first1, w2, size, weights,
          gen, rho, known, edges, dist, seen, pred, keys, ids, conn_best, conn_g, conn_at,
          start, start_ids, start_w, goals, conn_ids, conn_len, conn_goal, direct):  # fmt: skip
    """Shortest path from the start node to the target node; ``(goal index, vertex ids)``.

    Geometry: the grid's unit vectors ``u (N, 2)``, the discs, the arm, the edges' bubble bounds
    ``bounds (4,)`` and joint steps ``dq (4, 2)`` along the neighbour offsets ``slots (8, 2)``
    (forward four first). Window: ``N``, step (rad), its first grid index, width ``W2``, vertex
    count ``W`` and the slots' edge ``weights (8,)``. Scratch reused between searches, valid
    where stamped with ``gen`` (>= 1, new per search): per torus cell ``rho`` (``known ==
    gen``), per cell edge a verdict (``edges``: 2 gen free, 2 gen + 1 blocked), per window
    vertex plus start and target ``dist``, ``pred`` (``seen``: 2 gen queued, 2 gen + 1 done),
    the queue's ``keys`` and ``ids`` (room for ``9 (W + 2)``), per vertex its best connector to
    a goal (``conn_at == gen``). Links: start, its connectors' ids and lengths, goals, their
    connectors (``conn_*``) and the direct lines' lengths (inf: not certified).
    Returns goal index -1 when the target is unreachable.

    Per-vertex helpers are closures (inlined by numba): calls passing arrays would cost atomic
    reference-count updates per array, more than their arithmetic.
    """
    l1, l2 = lengths[0], lengths[1]
    inv1, inv2 = 1.0 / (l1 * l1), 1.0 / (l2 * l2)
    root1, root2 = math.sqrt(inv1), math.sqrt(inv2)
    vxs, vys, exs, eys, inv_e, nxs, nys, pmins, pmaxs = sat
    w1 = size // w2
    src, dst = size, size + 1
    queued, done = 2 * gen, 2 * gen + 1
    stack = np.empty((_STACK, 7))
    slack = np.zeros(goals.shape[0])
    for c in range(conn_ids.shape[0]):
        v, g = conn_ids[c], conn_goal[c]
        d0 = abs((first0 + v // w2) * step - goals[g, 0])
        d1 = abs((first1 + v % w2) * step - goals[g, 1])
        slack[g] = max(slack[g], max(d0, d1) + _SQRT2_1 * min(d0, d1) - conn_len[c])

    def cell(i, k):
        c = i * n + k
        if known[c] != gen:
            u0, u1 = u[i, 0], u[i, 1]
            j2 = (i + k) % n
            c0, s0 = u[j2, 0], u[j2, 1]
            e0, e1 = l1 * u0, l1 * u1
            f0, f1 = l2 * c0, l2 * s0
            best1 = np.inf
            best2 = np.inf
            for j in range(radii.shape[0]):  # cell_rho, inlined
                v0, v1 = centers[j, 0], centers[j, 1]
                best1 = min(best1, point_segment(v0, v1, 0.0, 0.0, e0, e1, inv1)[0] - radii[j])
                best2 = min(best2, point_segment(v0, v1, e0, e1, f0, f1, inv2)[0] - radii[j])
            best = min(best2, best1)
            for j in range(vxs.shape[0]):  # polygons, as cell_rho
                p1 = segment_polygon(j, 0.0, 0.0, e0, e1, inv1, root1, 0.0, 0.0, vxs, vys, exs,
                                     eys, inv_e, nxs, nys, pmins, pmaxs)  # fmt: skip
                p2 = segment_polygon(j, e0, e1, f0, f1, inv2, root2, 0.0, 0.0, vxs, vys, exs,
                                     eys, inv_e, nxs, nys, pmins, pmaxs)  # fmt: skip
                best = min(best, min(p2, p1))
            rho[c] = (best - link_radius) - margin
            known[c] = gen
        return rho[c]

    def edge(ci, ck, o):
        e = (ci * n + ck) * 4 + o
        if edges[e] >= queued:
            return edges[e] == queued
        ra = cell(ci, ck)
        rb = cell((ci + slots[o, 0]) % n, (ck + slots[o, 1]) % n)
        ok = ra > 0.0 and rb > 0.0
        if ok and not bounds[o] < ra + rb:
            qa0, qa1 = ci * step, ck * step
            ok = segment_free_inline(qa0, qa1, qa0 + dq[o, 0], qa1 + dq[o, 1], ra, rb, reach,
                                     lengths, centers, radii, link_radius, margin, max_depth,
                                     stack, sat)  # fmt: skip
        edges[e] = queued if ok else done
        return ok

    def heuristic(q0, q1):
        # The octile distance (the length of the shortest 8-connected move sequence, a norm
        # the grid's edges meet exactly) to each goal, less that goal's slack, the most it
        # exceeds a connector's straight segment to the goal: consistent along grid edges and
        # admissible; the start is expanded first and needs none.
        h = np.inf
        for g in range(goals.shape[0]):
            d0, d1 = abs(q0 - goals[g, 0]), abs(q1 - goals[g, 1])
            h = min(h, max(d0, d1) + _SQRT2_1 * min(d0, d1) - slack[g])
        return max(h, 0.0) * (1.0 - 1e-9)

    def push(count, key, v):
        j = count  # binary min-heap in keys, ids
        while j > 0:
            parent = (j - 1) >> 1
            if keys[parent] <= key:
                break
            keys[j], ids[j] = keys[parent], ids[parent]
            j = parent
        keys[j], ids[j] = key, v
        return count + 1

    def pop(count):
        top = ids[0]
        count -= 1
        key, v = keys[count], ids[count]
        j = 0
        while True:
            c = 2 * j + 1
            if c >= count:
                break
            if c + 1 < count and keys[c + 1] < keys[c]:
                c += 1
            if key <= keys[c]:
                break
            keys[j], ids[j] = keys[c], ids[c]
            j = c
        keys[j], ids[j] = key, v
        return top, count

    def relax(count, nb, nd, via):
        if seen[nb] < queued or nd < dist[nb]:
            dist[nb], pred[nb], seen[nb] = nd, via, queued
            h = 0.0
            if nb != dst:
                h = heuristic((first0 + nb // w2) * step, (first1 + nb % w2) * step)
            count = push(count, nd + h, nb)
        return count

    for c in range(conn_ids.shape[0]):
        v = conn_ids[c]
        if conn_at[v] != gen or conn_len[c] < conn_best[v]:
            conn_best[v], conn_g[v], conn_at[v] = conn_len[c], conn_goal[c], gen
    target_goal = -1
    dist[src], seen[src] = 0.0, queued
    count = push(0, 0.0, src)
    while count:
        v, count = pop(count)
        if seen[v] == done:
            continue
        seen[v] = done
        if v == dst:
            break
        dv = dist[v]
        if v == src:
            for j in range(start_ids.shape[0]):
                count = relax(count, start_ids[j], dv + start_w[j], src)
            for g in range(direct.shape[0]):
                if direct[g] < np.inf and (seen[dst] < queued or dv + direct[g] < dist[dst]):
                    count, target_goal = relax(count, dst, dv + direct[g], src), g
            continue
        uu, ww = v // w2, v % w2
        i, k = (uu + first0) % n, (ww + first1) % n
        if conn_at[v] == gen and (seen[dst] < queued or dv + conn_best[v] < dist[dst]):
            count, target_goal = relax(count, dst, dv + conn_best[v], v), conn_g[v]
        for s in range(slots.shape[0]):
            du, dw = slots[s, 0], slots[s, 1]
            nu, nw = uu + du, ww + dw
            if nu < 0 or nu >= w1 or nw < 0 or nw >= w2:
                continue
            nb = nu * w2 + nw
            if seen[nb] == done:
                continue
            # the forward edge of this cell, or the neighbour's forward edge back to it
            ok = edge(i, k, s) if s < 4 else edge((i + du) % n, (k + dw) % n, s - 4)
            if ok:
                count = relax(count, nb, dv + weights[s], v)
    if seen[dst] != done:
        return -1, np.zeros(0, dtype=np.int64)
    count = 0
    v = pred[dst]
    while v != src:
        count += 1
        v = pred[v]
    chain = np.empty(count, dtype=np.int64)
    v = pred[dst]
    for j in range(count - 1, -1, -1):
        chain[j] = v
        v = pred[v]
    return target_goal, chain


@_njit
def cells_rho(cells, u, centers, radii, lengths, link_radius, margin, sat):
    """``(K,)`` :func:`cell_rho` of torus cells ``i N + k``."""
    n = u.shape[0]
    out = np.empty(cells.shape[0])
    for j in range(cells.shape[0]):
        c = cells[j]
        out[j] = cell_rho(c // n, c % n, u, centers, radii, lengths[0], lengths[1], link_radius,
                          margin, sat)  # fmt: skip
    return out


@_njit
def segments_free(qa, qb, ra, rb, reach, lengths, centers, radii, link_radius, margin, max_depth,
                  sat):  # fmt: skip
    """``(K,)`` bool: :func:`segment_free` of each segment ``qa[j] -> qb[j]``."""
    out = np.empty(qa.shape[0], dtype=np.bool_)
    stack = np.empty((_STACK, 7))
    for j in range(qa.shape[0]):
        out[j] = segment_free(qa[j, 0], qa[j, 1], qb[j, 0], qb[j, 1], ra[j], rb[j], reach,
                              lengths, centers, radii, link_radius, margin, max_depth,
                              stack, sat)  # fmt: skip
    return out
