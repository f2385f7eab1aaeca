"""Compiled reachability sweep (numba; see :mod:`elastic.jit`): one call per sweep.

:func:`elastic.spacetime.sweep.sweep_reference` as loops over the reached cells and the moves:
the candidates of step ``k + 1`` are the in-window cells within ``s`` of ``R(k)``, measured in
one batch (:func:`elastic.spacetime.check_kernels.margins`); a free candidate takes the first
move, in the problem's preference order, whose predecessor is in ``R(k)`` and whose edge passes
``need[k, o, j] < m_j(p) + m_j(c)`` in every column; the goal node as the reference's
``_goal_step``. The set of candidates and every decision depend on nothing but the sets and the
margins, so the parent arrays equal the reference's. Finite scenes only (the caller routes
others to the reference).
"""

from __future__ import annotations

import numba
import numpy as np

from elastic.spacetime.check_kernels import margins

_njit = numba.njit(cache=True, nogil=True, error_model="numpy")  # IEEE division


@_njit
def _unravel(f, lo, shape, out):
    """``out (n,)``: the cell of flat window index ``f`` (C order)."""
    for i in range(shape.shape[0] - 1, -1, -1):
        out[i] = f % shape[i] + lo[i]
        f //= shape[i]


@_njit
def _ravel(cell, lo, shape):
    """The flat window index of ``cell (n,)``, or -1 outside the window."""
    f = 0
    for i in range(shape.shape[0]):
        a = cell[i] - lo[i]
        if a < 0 or a >= shape[i]:
            return -1
        f = f * shape[i] + a
    return f


@_njit
def _goal_step(k, goal, start, h, lo, shape, base, goal_m, step_limit, reach, cells, count,
               marg, goal_parent, cell):  # fmt: skip
    """``goal_parent[k + 1]`` from ``R(k)`` (``cells[:count]``, ``marg``) and the goal at k."""
    n, c = goal.shape[0], base.shape[1]
    for j in range(c):
        if not goal_m[k + 1, j] > 0.0:
            return
    if goal_parent[k] != -1:
        stay = True
        for j in range(c):
            stay = stay and base[k, j] < goal_m[k, j] + goal_m[k + 1, j]
        if stay:
            goal_parent[k + 1] = -2
            return
    best_d, best = np.inf, -1
    for b in range(count):
        _unravel(cells[b], lo, shape, cell)
        far, d = 0.0, 0.0
        for i in range(n):
            gap = abs(goal[i] - (start[i] + cell[i] * h))
            far = max(far, gap)
            d += reach[i] * gap
        if not far <= step_limit:
            continue
        ok = True
        for j in range(c):
            ok = ok and d + base[k, j] < marg[b, j] + goal_m[k + 1, j]
        if ok and (d < best_d or (d == best_d and cells[b] < best)):
            best_d, best = d, cells[b]
    if best >= 0:
        goal_parent[k + 1] = best


@_njit
def sweep(start, goal, h, lo, shape, offsets, need, base, times, start_m, goal_m, step_limit,
          reach, geo, eps, fv, ha, lower, upper, parent, goal_parent):  # fmt: skip
    """Fill ``parent (K + 1, W)`` int8 and ``goal_parent (K + 1,)`` (both -1 on entry) as
    :func:`elastic.spacetime.sweep.sweep_reference`; returns the number of cells measured."""
    n, size = start.shape[0], parent.shape[1]
    steps, n_moves, c = need.shape[0], offsets.shape[0], need.shape[2]
    for j in range(c):
        if not start_m[j] > 0.0:
            return 0
    cell = np.empty(n, dtype=np.int64)
    other = np.empty(n, dtype=np.int64)
    for i in range(n):
        cell[i] = 0
    first = _ravel(cell, lo, shape)
    parent[0, first] = 0
    same = True
    for i in range(n):
        same = same and start[i] == goal[i]
    if same:
        goal_parent[0] = -3
    cells = np.empty(size, dtype=np.int64)
    cells[0] = first
    count = 1
    marg = np.empty((1, c))
    marg[0] = start_m
    pos = np.full(size, -1, dtype=np.int64)
    cand_at = np.full(size, -1, dtype=np.int64)
    cand = np.empty(size, dtype=np.int64)
    measured = 0
    for k in range(steps):
        if count == 0 and goal_parent[k] == -1:
            break
        n_cand = 0
        for b in range(count):
            _unravel(cells[b], lo, shape, cell)
            for o in range(n_moves):
                for i in range(n):
                    other[i] = cell[i] + offsets[o, i]
                f = _ravel(other, lo, shape)
                if f >= 0 and cand_at[f] < 0:
                    cand_at[f] = n_cand
                    cand[n_cand] = f
                    n_cand += 1
        measured += n_cand
        q = np.empty((n_cand, n))
        t = np.full(n_cand, times[k + 1])
        for b in range(n_cand):
            _unravel(cand[b], lo, shape, cell)
            for i in range(n):
                q[b, i] = start[i] + cell[i] * h
        m = np.empty((n_cand, c))
        if n_cand:
            margins(q, t, geo, eps, fv, ha, lower, upper, m)
        for b in range(count):
            pos[cells[b]] = b
        codes = np.full(n_cand, -1, dtype=np.int64)
        kept = 0
        for b in range(n_cand):
            free = True
            for j in range(c):
                free = free and m[b, j] > 0.0
            if not free:
                continue
            _unravel(cand[b], lo, shape, cell)
            for o in range(n_moves):
                for i in range(n):
                    other[i] = cell[i] - offsets[o, i]
                f = _ravel(other, lo, shape)
                if f < 0 or pos[f] < 0:
                    continue
                ip = pos[f]
                ok = True
                for j in range(c):
                    ok = ok and need[k, o, j] < marg[ip, j] + m[b, j]
                if ok:
                    codes[b] = o
                    kept += 1
                    break
        for b in range(count):
            pos[cells[b]] = -1
        _goal_step(k, goal, start, h, lo, shape, base, goal_m, step_limit, reach, cells, count,
                   marg, goal_parent, cell)  # fmt: skip
        new_marg = np.empty((kept, c))
        count = 0
        for b in range(n_cand):
            cand_at[cand[b]] = -1
            if codes[b] >= 0:
                parent[k + 1, cand[b]] = codes[b]
                cells[count] = cand[b]
                new_marg[count] = m[b]
                count += 1
        marg = new_marg
    return measured
