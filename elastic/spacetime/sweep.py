"""The dense (q, t) reachability sweep on a joint lattice: which cells the arm can be in, when.

The lattice is ``start + h c`` for integer cells ``c (n,)`` (the joints are real numbers: the
plane, not the torus, as in the campaign's oracle), the time steps ``t_k = k Δt``, ``k = 0 ..
K``, ``K Δt >= H``, with ``s`` cells per step at the speed limit (``s h <= v Δt``: every lattice
move of at most ``s`` cells per joint keeps ``|q(t + Δt) - q(t)|_inf <= v Δt``). The window is
the cells within ``s K`` of the start in every joint (``v H`` around it), cut to the joint limits.

The sweep (LOOKAHEAD.md: "a dense (q, t) reachability sweep"), with waiting allowed:

    R(0) = {start},   R(k+1) = {c in Free(t_{k+1}) : some p in R(k), |c - p|_inf <= s,
                                 with the edge (p, t_k) -> (c, t_{k+1}) certified}

is the design's ``dilate(R(k), v Δt) ∩ Free(t_{k+1})`` with every edge of the dilation (the
stay ``p = c`` among them) held to the bubble bound of :mod:`elastic.spacetime.check` at depth 0:
``D_o + v_j Δt + δ_j(t_{k+1}) - δ_j(t_k) < m_j(p, t_k) + m_j(c, t_{k+1})`` per column j, ``D_o =
sum_i R_i |o_i| h``. So every lattice path it finds is a certified continuation (and the sets
are a subset of the plain dilation's: a step close to an obstacle needs the room its bound
asks). Each reached cell keeps the offset it was first reached by in a fixed preference order
(staying first, then the smallest moves): ``parent[k, cell]``, -1 where unreachable.

The goal need not be a lattice point: it is one more node, reached at ``t_{k+1}`` from a cell
``p in R(k)`` within the speed limit (``|goal - q_p|_inf <= v Δt``; the one with the least bound
``D``, then the lowest index) or by staying at the goal, each by the same certified edge test:
``goal_parent[k]`` is -1 (not reached), -2 (stayed), -3 (the start is the goal) or the cell.

Only the cells within ``s`` of ``R(k)`` are measured at step ``k + 1`` (``(2 s k + 1)^n`` at most,
about ``(4/3) K^3`` cells over a 2-joint sweep). :func:`sweep_reference` is the numpy reference,
:mod:`elastic.spacetime.sweep_kernels` the compiled one: their parent arrays are equal.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Scene
from elastic.spacetime.check import _writable, compiled_geometry
from elastic.spacetime.margin import Margin, column_margins, column_params, delta_of

STAY, START = -2, -3
"""``goal_parent`` codes besides -1 and a cell index: the goal stayed at, the start is the goal."""


@dataclass(frozen=True, eq=False)
class SweepProblem:
    """One sweep's lattice, window and tables (:func:`sweep_problem`).

    Attributes:
        start, goal: ``(n,)`` rad: the lattice origin (cell 0) and the goal node.
        h: cell size (rad); s: cells per step; dt: Δt (s); times: ``(K + 1,)`` s, ``k Δt``.
        step_limit: ``v Δt`` (rad), the most a joint moves in a step.
        lo: ``(n,)`` int64, the window's lowest cell per joint; shape: ``(n,)`` cells per joint.
        offsets: ``(O, n)`` int64, the moves in preference order (``offsets[0]`` is staying).
        need: ``(K, O, C)``: the edge bound ``D_o + base[k, j]`` per step, move and column.
        base: ``(K, C)``: ``v_j Δt + δ_j(t_{k+1}) - δ_j(t_k)``, the bound without ``D``.
        start_margins: ``(C,)`` the start's column margins at t = 0.
        goal_margins: ``(K + 1, C)`` the goal's column margins at every step.
        reach: ``(n,)`` the arm's :attr:`~elastic.PlanarArm.reach`.
    """

    start: NDArray
    goal: NDArray
    h: float
    s: int
    dt: float
    times: NDArray
    step_limit: float
    lo: NDArray
    shape: NDArray
    offsets: NDArray
    need: NDArray
    base: NDArray
    start_margins: NDArray
    goal_margins: NDArray
    reach: NDArray

    @property
    def steps(self) -> int:
        """K, the number of time steps."""
        return len(self.times) - 1

    @property
    def size(self) -> int:
        """The window's cell count."""
        return int(np.prod(self.shape))

    def coords(self, flat: NDArray) -> NDArray:
        """``(..., n)`` int cells of flat window indices ``(...)``."""
        return np.stack(np.unravel_index(flat, tuple(self.shape.tolist())), -1) + self.lo

    def flat(self, cells: NDArray) -> NDArray:
        """``(...)`` flat window indices of in-window cells ``(..., n)``."""
        idx = tuple(np.moveaxis(cells - self.lo, -1, 0))
        return np.ravel_multi_index(idx, tuple(self.shape.tolist()))

    def inside(self, cells: NDArray) -> NDArray:
        """``(...)`` bool: the cells ``(..., n)`` lie in the window."""
        return np.all((cells >= self.lo) & (cells < self.lo + self.shape), axis=-1)

    def configs(self, cells: NDArray) -> NDArray:
        """``(..., n)`` rad: ``start + c h`` (the kernels' arithmetic)."""
        return self.start + cells * self.h


def _window(arm: PlanarArm, start: NDArray, h: float, half: int) -> tuple[NDArray, NDArray]:
    """``(lo, shape)``: the cells within ``half`` of the start, cut to the joint limits (a cell
    ``start + c h`` inside ``[lower, upper]``, tested in floating point)."""
    lo, hi = np.full(arm.n, -half), np.full(arm.n, half)
    for i in np.flatnonzero(arm.limited).tolist():
        low, up = float(arm.lower[i]), float(arm.upper[i])
        a = math.ceil((low - start[i]) / h)
        while start[i] + a * h < low:
            a += 1
        while a > -half and start[i] + (a - 1) * h >= low:
            a -= 1
        b = math.floor((up - start[i]) / h)
        while start[i] + b * h > up:
            b -= 1
        while b < half and start[i] + (b + 1) * h <= up:
            b += 1
        lo[i], hi[i] = max(lo[i], a), min(hi[i], b)
    return lo.astype(np.int64), (hi - lo + 1).astype(np.int64)


def move_order(n: int, s: int) -> NDArray:
    """``(O, n)`` int64: every move of at most ``s`` cells per joint, staying first, then by the
    cells moved (``sum |o_i|``), then lexicographically."""
    moves = list(itertools.product(range(-s, s + 1), repeat=n))
    moves.sort(key=lambda o: (sum(abs(x) for x in o), o))
    return np.array(moves, dtype=np.int64).reshape(-1, n)


def sweep_problem(
    arm: PlanarArm,
    scene: Scene,
    start: NDArray,
    goal: NDArray,
    margin: Margin,
    h: float,
    s: int,
    dt: float,
    steps: int,
    step_limit: float,
) -> SweepProblem:
    """The lattice and tables of one sweep (validated inputs: ``start`` and ``goal`` inside the
    limits, ``goal`` the image of the goal to reach, ``s h <= step_limit``)."""
    times = np.arange(steps + 1) * dt
    lo, shape = _window(arm, start, h, s * steps)
    offsets = move_order(arm.n, s)
    bounds = np.zeros(len(offsets))
    for i, r in enumerate(arm.reach.tolist()):  # joint by joint, as the kernels sum
        bounds = bounds + r * (np.abs(offsets[:, i]) * h)
    eps, fv, ha, speed = column_params(scene, margin)
    delta = delta_of(eps, fv, ha, times[:, None])  # (K + 1, C)
    base = speed * dt + (delta[1:] - delta[:-1])  # (K, C)
    need = bounds[None, :, None] + base[:, None, :]  # (K, O, C)
    goal_m = column_margins(arm, scene, np.broadcast_to(goal, (steps + 1, arm.n)), times, margin)
    start_m = column_margins(arm, scene, start[None], np.zeros(1), margin)[0]
    return SweepProblem(
        start=start, goal=goal, h=h, s=s, dt=dt, times=times, step_limit=step_limit, lo=lo,
        shape=shape, offsets=offsets, need=need, base=base, start_margins=start_m,
        goal_margins=goal_m, reach=np.array(arm.reach, dtype=float),
    )  # fmt: skip


def run_sweep(
    arm: PlanarArm, scene: Scene, problem: SweepProblem, margin: Margin
) -> tuple[NDArray, NDArray, int]:
    """``(parent (K + 1, cells) int8, goal_parent (K + 1,) int64, cells measured)``: compiled
    when the kernels are on and the scene is finite, else :func:`sweep_reference`."""
    geo = compiled_geometry(arm, scene)
    if geo is None:
        return sweep_reference(arm, scene, problem, margin)
    from elastic.spacetime import sweep_kernels

    eps, fv, ha, _ = column_params(scene, margin)
    p = problem
    parent = np.full((p.steps + 1, p.size), -1, dtype=np.int8)
    goal_parent = np.full(p.steps + 1, -1, dtype=np.int64)
    kernel: Any = sweep_kernels.sweep  # a numba dispatcher
    count = kernel(_writable(p.start), _writable(p.goal), float(p.h), _writable(p.lo, np.int64),
                   _writable(p.shape, np.int64), _writable(p.offsets, np.int64),
                   _writable(p.need), _writable(p.base), _writable(p.times),
                   _writable(p.start_margins), _writable(p.goal_margins), float(p.step_limit),
                   p.reach, geo, eps, fv, ha, _writable(arm.lower), _writable(arm.upper),
                   parent, goal_parent)  # fmt: skip
    return parent, goal_parent, int(count)


def _goal_step(
    p: SweepProblem, k: int, cells: NDArray, margins: NDArray, goal_parent: NDArray
) -> None:
    """``goal_parent[k + 1]`` from ``R(k)`` (``cells``, their ``margins``) and the goal at k."""
    g_next = p.goal_margins[k + 1]
    if not np.all(g_next > 0):
        return
    base = p.base[k]
    if goal_parent[k] != -1 and np.all(base < p.goal_margins[k] + g_next):
        goal_parent[k + 1] = STAY
        return
    if not len(cells):
        return
    q = p.configs(p.coords(cells))
    gap = np.abs(p.goal - q)
    near = np.max(gap, axis=1) <= p.step_limit
    d = np.zeros(len(cells))
    for i, r in enumerate(p.reach.tolist()):
        d = d + r * gap[:, i]
    ok = near & np.all(d[:, None] + base < margins + g_next, axis=1)
    if ok.any():
        idx = np.flatnonzero(ok)
        best = idx[np.lexsort((cells[idx], d[idx]))[0]]
        goal_parent[k + 1] = cells[best]


def sweep_reference(
    arm: PlanarArm, scene: Scene, problem: SweepProblem, margin: Margin
) -> tuple[NDArray, NDArray, int]:
    """The numpy reference of :func:`run_sweep` (module docstring), one step at a time."""
    p = problem
    steps, size = p.steps, p.size
    parent = np.full((steps + 1, size), -1, dtype=np.int8)
    goal_parent = np.full(steps + 1, -1, dtype=np.int64)
    if not np.all(p.start_margins > 0):
        return parent, goal_parent, 0
    start_flat = int(p.flat(np.zeros(arm.n, dtype=np.int64)))
    parent[0, start_flat] = 0
    if np.array_equal(p.start, p.goal):
        goal_parent[0] = START
    cells = np.array([start_flat])
    marg = p.start_margins[None]
    pos = np.full(size, -1)
    count = 0
    for k in range(steps):
        if not len(cells) and goal_parent[k] == -1:
            break
        here = p.coords(cells)  # (P, n)
        cand = np.zeros(size, dtype=bool)
        for o in p.offsets:
            c = here + o
            cand[p.flat(c[p.inside(c)])] = True
        new = np.flatnonzero(cand)
        count += len(new)
        cc = p.coords(new)
        m = np.zeros((0, p.need.shape[2]))
        if len(new):
            m = column_margins(arm, scene, p.configs(cc), p.times[k + 1], margin)
        free = np.all(m > 0, axis=1)
        pos[cells] = np.arange(len(cells))
        code = np.full(len(new), -1, dtype=np.int8)
        for oi, o in enumerate(p.offsets):
            prev = cc - o
            inside = p.inside(prev)
            ip = np.full(len(new), -1)
            ip[inside] = pos[p.flat(prev[inside])]
            ok = free & (code < 0) & (ip >= 0)
            ok[ok] = np.all(p.need[k, oi] < marg[ip[ok]] + m[ok], axis=1)
            code[ok] = oi
        pos[cells] = -1
        _goal_step(p, k, cells, marg, goal_parent)
        parent[k + 1, new] = code
        keep = code >= 0
        cells, marg = new[keep], m[keep]
    return parent, goal_parent, count
