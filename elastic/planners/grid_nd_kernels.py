"""Compiled A* on the n-link grid graph of :mod:`elastic.planners.grid_nd` (numba; see
:mod:`elastic.jit`).

The graph is the reference's: the window's vertices, the ``3^n - 1`` neighbour edges certified by
the bubble bound and then by bisection (:func:`elastic.planners.grid_nd.segments_free`'s verdict,
depth
first), the start's and goals' connectors. A torus cell's clearance is computed when the search
first needs it, by the arithmetic of :class:`elastic.geometry.clearance.ClearanceKernel` (discs:
``|c - a - s e| - r``, ``s = clip((c - a) . e / l^2, 0, 1)``; polygons by separating axes: the
distances of :mod:`elastic.geometry.distance_kernels`), each link's radius subtracted, joint 0 at
the arm's base; an edge's verdict when first needed, once per torus cell and offset.

A* (Hart, Nilsson & Raphael 1968) with the grid distance to the nearest goal as heuristic: for
``|dq| / h`` sorted ``d_1 >= ... >= d_n`` (``d_{n+1} = 0``), ``h sum_k sqrt(k) (d_k - d_{k+1})``,
the length of the shortest move sequence in the free grid (a norm the edges meet exactly), less
the goal's slack (the most it exceeds a connector's straight segment), so h is consistent along
grid edges and admissible: the first time the target leaves the queue its distance is the
shortest in the graph.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from elastic.geometry.distance_kernels import point_segment, segment_polygon_sat

_njit = numba.njit(cache=True, nogil=True, error_model="numpy")
_STACK = 64
_SQRT2 = math.sqrt(2.0)
_SQRT3 = math.sqrt(3.0)


@_njit
def clearance(q, lengths, radii, base, centers, cradii, sat):
    """Clearance of configuration ``q (n,)`` to the discs and the polygons of ``sat``."""
    ax, ay, theta = base[0], base[1], 0.0
    best = np.inf
    for k in range(q.shape[0]):
        theta += q[k]
        length = lengths[k]
        ex, ey = math.cos(theta) * length, math.sin(theta) * length
        inv = 1.0 / (length * length)
        link = np.inf
        for j in range(cradii.shape[0]):
            d = point_segment(centers[j, 0], centers[j, 1], ax, ay, ex, ey, inv)[0]
            link = min(link, d - cradii[j])
        root = math.sqrt(inv)
        for j in range(sat[0].shape[0]):
            link = min(link, segment_polygon_sat(j, ax, ay, ex, ey, inv, root, 0.0, 0.0, sat))
        best = min(best, link - radii[k])
        ax, ay = ax + ex, ay + ey
    return best


@_njit
def segment_free(qa, qb, ra, rb, reach, geo, margin, max_depth, stack):
    """``segments_free`` of one segment ``qa -> qb``: bubble bound, bisection to ``max_depth``."""
    lengths, radii, base, centers, cradii, sat = geo
    n = qa.shape[0]
    if not (ra > 0.0 and rb > 0.0):
        return False
    stack[0, :n], stack[0, n : 2 * n] = qa, qb
    stack[0, 2 * n], stack[0, 2 * n + 1], stack[0, 2 * n + 2] = ra, rb, 0.0
    top = 1
    qm = np.empty(n)
    while top:
        top -= 1
        row = stack[top]
        bound = 0.0
        for k in range(n):
            bound += abs(row[n + k] - row[k]) * reach[k]
        r_a, r_b, depth = row[2 * n], row[2 * n + 1], row[2 * n + 2]
        if bound < r_a + r_b:
            continue
        if depth >= max_depth:
            return False
        for k in range(n):
            qm[k] = 0.5 * (row[k] + row[n + k])
        rm = clearance(qm, lengths, radii, base, centers, cradii, sat) - margin
        if not rm > 0.0:
            return False
        hi = stack[top + 1]
        for k in range(n):
            hi[k], hi[n + k] = qm[k], row[n + k]
            row[n + k] = qm[k]
        hi[2 * n], hi[2 * n + 1], hi[2 * n + 2] = rm, r_b, depth + 1.0
        row[2 * n + 1], row[2 * n + 2] = rm, depth + 1.0
        top += 2
    return True


@_njit
def _grid_distance(q, goal):
    """The grid distance (rad) from ``q`` to ``goal`` (module docstring), for 1 to 3 joints."""
    n = q.shape[0]
    d1 = abs(q[0] - goal[0])
    d2 = abs(q[1] - goal[1]) if n > 1 else 0.0
    d3 = abs(q[2] - goal[2]) if n > 2 else 0.0
    if d1 < d2:
        d1, d2 = d2, d1
    if d2 < d3:
        d2, d3 = d3, d2
    if d1 < d2:
        d1, d2 = d2, d1
    return (d1 - d2) + _SQRT2 * (d2 - d3) + _SQRT3 * d3


@_njit
def _push(keys, ids, count, key, v):
    if count == keys.shape[0]:
        keys = np.concatenate((keys, np.empty_like(keys)))
        ids = np.concatenate((ids, np.empty_like(ids)))
    j = count
    while j > 0:
        parent = (j - 1) >> 1
        if keys[parent] <= key:
            break
        keys[j], ids[j] = keys[parent], ids[parent]
        j = parent
    keys[j], ids[j] = key, v
    return keys, ids, count + 1


@_njit
def _pop(keys, ids, count):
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


@_njit
def astar(n_cells, step, first, shape, fwd, bounds, reach, geo, margin, max_depth,
          start_ids, start_w, goals, conn_ids, conn_len, conn_goal, direct):  # fmt: skip
    """Shortest path from the start to a goal: ``(goal index, window vertex ids)``; -1 if none.

    Window: ``first (n,)``, ``shape (n,)``; forward offsets ``fwd (F, n)`` and their bubble bounds
    ``bounds (F,)``; ``geo`` = (lengths, link radii, base, disc centres, disc radii, sat). Links:
    the start's connectors (ids, lengths), the goals, their connectors (ids, lengths, goal index)
    and the direct lines' lengths (inf: not certified).
    """
    n = first.shape[0]
    n_fwd = fwd.shape[0]
    size = 1
    for k in range(n):
        size *= shape[k]
    cells = n_cells**n
    rho = np.empty(cells)
    known = np.zeros(cells, dtype=np.uint8)
    verdict = np.zeros(cells * n_fwd, dtype=np.uint8)  # 0 unknown, 1 free, 2 blocked
    src, dst = size, size + 1
    dist = np.empty(size + 2)
    pred = np.empty(size + 2, dtype=np.int64)
    seen = np.zeros(size + 2, dtype=np.uint8)  # 0 new, 1 queued, 2 done
    # each connector vertex's best connector, sorted by vertex id (binary search when expanded)
    order = np.argsort(conn_ids)
    c_ids = np.empty(order.shape[0], dtype=np.int64)
    c_best = np.empty(order.shape[0])
    c_goal = np.empty(order.shape[0], dtype=np.int64)
    m = 0
    for c in order:
        if m > 0 and c_ids[m - 1] == conn_ids[c]:
            if conn_len[c] < c_best[m - 1]:
                c_best[m - 1], c_goal[m - 1] = conn_len[c], conn_goal[c]
            continue
        c_ids[m], c_best[m], c_goal[m] = conn_ids[c], conn_len[c], conn_goal[c]
        m += 1
    c_ids, c_best, c_goal = c_ids[:m], c_best[:m], c_goal[:m]
    stack = np.empty((_STACK, 2 * n + 3))
    lengths, radii, base, centers, cradii, sat = geo
    slack = np.zeros(goals.shape[0])
    u = np.empty(n, dtype=np.int64)
    w = np.empty(n, dtype=np.int64)
    q = np.empty(n)
    qb = np.empty(n)
    for c in range(conn_ids.shape[0]):
        v, g = conn_ids[c], conn_goal[c]
        rem = v
        for k in range(n - 1, -1, -1):
            q[k] = (first[k] + rem % shape[k]) * step
            rem //= shape[k]
        slack[g] = max(slack[g], _grid_distance(q, goals[g]) - conn_len[c])
    keys = np.empty(1024)
    ids = np.empty(1024, dtype=np.int64)
    dist[src], seen[src], pred[src] = 0.0, 1, -1
    keys, ids, count = _push(keys, ids, 0, 0.0, src)
    target_goal = -1
    while count:
        v, count = _pop(keys, ids, count)
        if seen[v] == 2:
            continue
        seen[v] = 2
        if v == dst:
            break
        dv = dist[v]
        if v == src:
            for j in range(start_ids.shape[0]):
                nb, nd = start_ids[j], dv + start_w[j]
                if seen[nb] == 0 or nd < dist[nb]:
                    dist[nb], pred[nb], seen[nb] = nd, src, 1
                    keys, ids, count = _push(keys, ids, count, nd, nb)
            for g in range(direct.shape[0]):
                nd = dv + direct[g]
                if nd < np.inf and (seen[dst] == 0 or nd < dist[dst]):
                    dist[dst], pred[dst], seen[dst], target_goal = nd, src, 1, g
                    keys, ids, count = _push(keys, ids, count, nd, dst)
            continue
        rem = v
        for k in range(n - 1, -1, -1):
            u[k] = rem % shape[k]
            rem //= shape[k]
        at = np.searchsorted(c_ids, v)
        if at < m and c_ids[at] == v:
            nd = dv + c_best[at]
            if seen[dst] == 0 or nd < dist[dst]:
                dist[dst], pred[dst], seen[dst], target_goal = nd, v, 1, c_goal[at]
                keys, ids, count = _push(keys, ids, count, nd, dst)
        for s in range(2 * n_fwd):
            o = s % n_fwd
            sign = 1 if s < n_fwd else -1
            nb = 0
            inside = True
            for k in range(n):
                w[k] = u[k] + sign * fwd[o, k]
                if w[k] < 0 or w[k] >= shape[k]:
                    inside = False
                nb = nb * shape[k] + w[k]
            if not inside or seen[nb] == 2:
                continue
            # the forward edge o from the lower end: this vertex (s < F) or the neighbour
            ca = 0
            cb = 0
            for k in range(n):
                lo = u[k] if sign > 0 else w[k]
                q[k] = (first[k] + lo) * step
                ia = (first[k] + lo) % n_cells
                ib = (ia + fwd[o, k]) % n_cells
                ca = ca * n_cells + ia
                cb = cb * n_cells + ib
            e = ca * n_fwd + o
            if verdict[e] == 0:
                for c2 in (ca, cb):
                    if known[c2] == 0:
                        rem = c2
                        for k in range(n - 1, -1, -1):
                            qb[k] = (rem % n_cells) * step
                            rem //= n_cells
                        rho[c2] = clearance(qb, lengths, radii, base, centers, cradii, sat) - margin
                        known[c2] = 1
                ra, rb = rho[ca], rho[cb]
                ok = ra > 0.0 and rb > 0.0
                if ok and not bounds[o] < ra + rb:
                    for k in range(n):
                        qb[k] = q[k] + fwd[o, k] * step
                    ok = segment_free(q, qb, ra, rb, reach, geo, margin, max_depth, stack)
                verdict[e] = 1 if ok else 2
            if verdict[e] != 1:
                continue
            length = 0.0
            for k in range(n):
                length += fwd[o, k] * fwd[o, k]
            nd = dv + math.sqrt(length) * step
            if seen[nb] == 0 or nd < dist[nb]:
                dist[nb], pred[nb], seen[nb] = nd, v, 1
                for k in range(n):
                    q[k] = (first[k] + w[k]) * step
                h = np.inf
                for g in range(goals.shape[0]):
                    h = min(h, _grid_distance(q, goals[g]) - slack[g])
                keys, ids, count = _push(keys, ids, count, nd + max(h, 0.0) * (1.0 - 1e-9), nb)
    if seen[dst] != 2:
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
def segments_free(qa, qb, ra, rb, reach, geo, margin, max_depth):
    """``(K,)`` bool: :func:`segment_free` of each segment ``qa[j] -> qb[j]``."""
    out = np.empty(qa.shape[0], dtype=np.bool_)
    stack = np.empty((_STACK, 2 * qa.shape[1] + 3))
    for j in range(qa.shape[0]):
        out[j] = segment_free(qa[j], qb[j], ra[j], rb[j], reach, geo, margin, max_depth, stack)
    return out


@_njit
def configs_rho(q, geo, margin):
    """``(K,)`` clearance minus ``margin`` of configurations ``q (K, n)``."""
    lengths, radii, base, centers, cradii, sat = geo
    out = np.empty(q.shape[0])
    for j in range(q.shape[0]):
        out[j] = clearance(q[j], lengths, radii, base, centers, cradii, sat) - margin
    return out
