"""Compiled A* on the grid graph of :mod:`elastic.planners.grid_graph` (numba; see
:mod:`elastic.jit`), for arms of 1 to 3 links.

The graph is the reference's (:func:`elastic.planners.grid_search.reference_search`), vertex by
vertex and edge by edge, evaluated lazily: a torus cell's clearance when the search first needs
it, by the arithmetic of :func:`elastic.planners.cspace_chain.chain_clearance` (link k from ``o_k``
along the grid's unit vector ``u`` of index ``(i_0 + ... + i_k) mod N``, ``o_{k+1} = o_k + l_k
u``; a disc's distance ``|v - t u| - r`` with ``v = c - o_k``, ``t = clip(v . u, 0, l_k)``, as
``sqrt(|v|^2 - 2 t v . u + t^2)``; polygons by separating axes), each link's radius subtracted;
an edge's verdict when first needed, once per torus cell and forward offset, by the bubble bound
and then the bisection of :func:`elastic.planners.segment_kernels.segment_free`.

A* (Hart, Nilsson & Raphael 1968) with the grid distance to the nearest goal as heuristic: for
``|dq|`` sorted ``d_1 >= d_2 >= d_3`` (missing joints 0), ``d_1 + (sqrt 2 - 1) d_2 + (sqrt 3 -
sqrt 2) d_3``, the length of the shortest move sequence in the free grid (an ordered weighted
L1 norm that every edge meets exactly; the octile distance for 2 links), less the goal's slack
(the most it exceeds a connector's straight segment to the goal): consistent along grid edges and
admissible, so the first time the target leaves the queue its distance is the shortest in the
graph; among paths of equal length the search may pick another than the reference.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from elastic.geometry.distance_kernels import point_segment, segment_polygon
from elastic.planners.segment_kernels import STACK, segment_free_inline

_njit = numba.njit(cache=True, nogil=True, error_model="numpy")  # IEEE division
_inline = numba.njit(cache=True, nogil=True, inline="always", error_model="numpy")
_SQRT2_1 = math.sqrt(2.0) - 1.0
_SQRT3_2 = math.sqrt(3.0) - math.sqrt(2.0)


@_inline
def cell_clearance(c, n, u, geo):
    """Clearance (length units) of flat torus cell ``c`` (row-major, base ``N``) of an ``n``-link
    arm: ``chain_clearance`` (module docstring); ``u (N, 2)`` the grid's unit vectors."""
    lengths, radii, base, centers, cradii, sat = geo
    vxs, vys, exs, eys, inv_e, nxs, nys, pmins, pmaxs = sat
    n_cells = u.shape[0]
    place = 1
    for _ in range(n - 1):
        place *= n_cells
    ax, ay = base[0], base[1]
    index, rem = 0, c
    best = np.inf
    for k in range(n):
        digit = rem // place
        rem -= digit * place
        place //= n_cells
        index = (index + digit) % n_cells  # theta_k's grid index
        u0, u1 = u[index, 0], u[index, 1]
        length = lengths[k]
        link = np.inf
        ex, ey = length * u0, length * u1
        inv = 1.0 / (length * length)
        for j in range(cradii.shape[0]):
            d = point_segment(centers[j, 0], centers[j, 1], ax, ay, ex, ey, inv)[0]
            link = min(link, d - cradii[j])
        if vxs.shape[0]:
            root = math.sqrt(inv)
            for j in range(vxs.shape[0]):
                p = segment_polygon(j, ax, ay, ex, ey, inv, root, 0.0, 0.0, vxs, vys, exs, eys,
                                    inv_e, nxs, nys, pmins, pmaxs)  # fmt: skip
                link = min(link, p)
        best = min(best, link - radii[k])
        ax, ay = ax + ex, ay + ey
    return best


@_njit
def cells_rho(cells, n, u, geo, margin):
    """``(K,)`` :func:`cell_clearance` less ``margin`` of the flat torus cells ``cells (K,)``."""
    out = np.empty(cells.shape[0])
    for j in range(cells.shape[0]):
        out[j] = cell_clearance(cells[j], n, u, geo) - margin
    return out


@_inline
def grid_distance(x0, x1, x2):
    """The grid distance (rad, module docstring) of joint steps ``|dq| = (x0, x1, x2)`` (0 for a
    missing joint): sorted down by a sorting network, ``d_1 + (sqrt 2 - 1) d_2 + (sqrt 3 - sqrt
    2) d_3``."""
    a, b = max(x0, x1), min(x0, x1)
    b, c = max(b, x2), min(b, x2)
    a, b = max(a, b), min(a, b)
    return a + _SQRT2_1 * b + _SQRT3_2 * c


@_inline
def _to_goal(c0, c1, c2, goals, g):
    """:func:`grid_distance` from the configuration ``(c0, c1, c2)`` (its first n) to goal g."""
    n = goals.shape[1]
    x1 = abs(c1 - goals[g, 1]) if n > 1 else 0.0
    x2 = abs(c2 - goals[g, 2]) if n > 2 else 0.0
    return grid_distance(abs(c0 - goals[g, 0]), x1, x2)


@_inline
def _push(keys, ids, count, key, v):
    j = count  # binary min-heap in keys, ids
    while j > 0:
        parent = (j - 1) >> 1
        if keys[parent] <= key:
            break
        keys[j], ids[j] = keys[parent], ids[parent]
        j = parent
    keys[j], ids[j] = key, v
    return count + 1


@_inline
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
def astar(u, geo, reach, margin, max_depth, fwd, bounds, slots, weights, wdelta, tdelta,
          step, first, shape, torus, gen, rho, known, edges, dist, seen, pred, conn_at, keys, ids,
          start_ids, start_w, goals, conn_ids, conn_len, conn_goal, direct):  # fmt: skip
    """Shortest path from the start node to the target node: ``(goal index, window vertex ids,
    keys, ids)``, goal index -1 when the target is unreachable.

    Geometry: the grid's unit vectors ``u (N, 2)``, ``geo`` (``segment_kernels``), the reach.
    Offsets: forward ``fwd (F, n)`` with their bubble bounds ``bounds (F,)`` and torus-cell
    deltas ``tdelta (F,)``; ``slots (2F, n)`` forward then backward, their ``weights`` (rad) and
    window-id deltas ``wdelta``. Window: ``step`` (rad), ``first`` and ``shape`` tuples of n ints
    (a tuple's length is part of its type: one specialisation per number of links, whose loops
    over the joints the compiler unrolls), ``torus (n, max shape)`` each joint's window index to
    its torus index, ``(first + u) mod N``. Scratch
    reused between searches, valid where stamped with ``gen`` (1 to 126, new per search): per
    torus cell ``rho`` (``known == gen``), per cell and offset a verdict (``edges``: 2 gen free,
    2 gen + 1 blocked), per window vertex and the start and target nodes ``dist``, ``pred``
    (``seen``: 2 gen queued, 2 gen + 1 done) and ``conn_at`` (a goal connector), the heap's
    ``keys`` and ``ids`` (grown when full, returned). Links: :class:`grid_graph.Links`.
    """
    n, n_fwd, n_cells = len(first), fwd.shape[0], u.shape[0]  # n: a compile-time constant
    size = 1
    for k in range(n):
        size *= shape[k]
    src, dst = size, size + 1
    queued, done = 2 * gen, 2 * gen + 1
    stack = np.empty((STACK, 2 * n + 3))
    qa, qb, qm, q = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    ui, ti, ia = np.empty(n, np.int64), np.empty(n, np.int64), np.empty(n, np.int64)
    # each connector vertex's shortest connector (the first of equals), sorted by vertex id
    order = np.argsort(conn_ids, kind="mergesort")
    c_ids = np.empty(order.shape[0], dtype=np.int64)
    c_best, c_goal = np.empty(order.shape[0]), np.empty(order.shape[0], dtype=np.int64)
    m = 0
    for c in order:
        if m > 0 and c_ids[m - 1] == conn_ids[c]:
            if conn_len[c] < c_best[m - 1]:
                c_best[m - 1], c_goal[m - 1] = conn_len[c], conn_goal[c]
            continue
        c_ids[m], c_best[m], c_goal[m] = conn_ids[c], conn_len[c], conn_goal[c]
        conn_at[conn_ids[c]] = gen
        m += 1
    slack = np.zeros(goals.shape[0])
    for c in range(conn_ids.shape[0]):
        rem = conn_ids[c]
        for k in range(n - 1, -1, -1):
            q[k] = (first[k] + rem % shape[k]) * step
            rem //= shape[k]
        g = conn_goal[c]
        d = _to_goal(q[0], q[1 % n], q[2 % n], goals, g)
        slack[g] = max(slack[g], d - conn_len[c])

    def cell(c):
        if known[c] != gen:
            rho[c] = cell_clearance(c, n, u, geo) - margin
            known[c] = gen
        return rho[c]

    def edge(ca, o):  # the forward edge o from torus cell ca
        e = ca * n_fwd + o
        if edges[e] >= queued:
            return edges[e] == queued
        place = 1
        for _ in range(n - 1):
            place *= n_cells
        rem, cb = ca, 0
        for k in range(n):
            digit = rem // place
            rem -= digit * place
            place //= n_cells
            qa[k] = digit * step
            cb = cb * n_cells + (digit + fwd[o, k]) % n_cells
        ra, rb = cell(ca), cell(cb)
        ok = ra > 0.0 and rb > 0.0
        if ok and not bounds[o] < ra + rb:
            for k in range(n):
                qb[k] = qa[k] + fwd[o, k] * step
            ok = segment_free_inline(qa, qb, ra, rb, reach, geo, margin, max_depth, stack, qm)
        edges[e] = queued if ok else done
        return ok

    def heuristic(c0, c1, c2):  # of the configuration (c0, c1, c2), its first n
        h = np.inf
        for g in range(goals.shape[0]):
            h = min(h, _to_goal(c0, c1, c2, goals, g) - slack[g])
        return max(h, 0.0) * (1.0 - 1e-9)

    def improves(nb, nd, via):
        if seen[nb] < queued or nd < dist[nb]:
            dist[nb], pred[nb], seen[nb] = nd, via, queued
            return True
        return False

    target_goal = -1
    dist[src], seen[src] = 0.0, queued
    count = _push(keys, ids, 0, 0.0, src)
    room = max(2 * n_fwd + 1, start_ids.shape[0] + direct.shape[0]) + 1
    while count:
        if count + room > keys.shape[0]:  # at most `room` pushes per expansion
            keys = np.concatenate((keys, np.empty_like(keys)))
            ids = np.concatenate((ids, np.empty_like(ids)))
        v, count = _pop(keys, ids, count)
        if seen[v] == done:
            continue
        seen[v] = done
        if v == dst:
            break
        dv = dist[v]
        if v == src:
            for j in range(start_ids.shape[0]):
                nb = start_ids[j]
                if improves(nb, dv + start_w[j], src):
                    rem = nb
                    for k in range(n - 1, -1, -1):
                        q[k] = (first[k] + rem % shape[k]) * step
                        rem //= shape[k]
                    h = heuristic(q[0], q[1 % n], q[2 % n])
                    count = _push(keys, ids, count, dist[nb] + h, nb)
            for g in range(direct.shape[0]):
                if direct[g] < np.inf and improves(dst, dv + direct[g], src):
                    count, target_goal = _push(keys, ids, count, dist[dst], dst), g
            continue
        rem, interior, cv, nowrap = v, True, 0, True
        for k in range(n - 1, 0, -1):
            ui[k] = rem % shape[k]
            rem //= shape[k]
        ui[0] = rem
        for k in range(n):
            interior &= 0 < ui[k] < shape[k] - 1
            ia[k] = first[k] + ui[k]  # the grid index
            ti[k] = torus[k, ui[k]]  # the torus cell's, ia mod N
            cv = cv * n_cells + ti[k]
            nowrap &= 0 < ti[k] < n_cells - 1
        if conn_at[v] == gen:
            at = np.searchsorted(c_ids[:m], v)
            if at < m and c_ids[at] == v and improves(dst, dv + c_best[at], v):
                count, target_goal = _push(keys, ids, count, dist[dst], dst), c_goal[at]
        for s in range(2 * n_fwd):
            nb = v + wdelta[s]
            if not interior:
                inside = True
                for k in range(n):
                    inside &= 0 <= ui[k] + slots[s, k] < shape[k]
                if not inside:
                    continue
            if seen[nb] == done:
                continue
            # the forward edge of this cell, or the neighbour's forward edge back to it
            if s < n_fwd:
                ok = edge(cv, s)
            elif nowrap:
                ok = edge(cv - tdelta[s - n_fwd], s - n_fwd)
            else:
                ca = 0
                for k in range(n):
                    ca = ca * n_cells + (ti[k] + slots[s, k]) % n_cells
                ok = edge(ca, s - n_fwd)
            if ok and improves(nb, dv + weights[s], v):
                c0 = (ia[0] + slots[s, 0]) * step
                c1 = (ia[1] + slots[s, 1]) * step if n > 1 else 0.0
                c2 = (ia[2] + slots[s, 2]) * step if n > 2 else 0.0
                count = _push(keys, ids, count, dist[nb] + heuristic(c0, c1, c2), nb)
    if seen[dst] != done:
        return -1, np.zeros(0, dtype=np.int64), keys, ids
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
    return target_goal, chain, keys, ids
