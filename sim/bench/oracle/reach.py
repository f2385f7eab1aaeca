"""Reachable sets of the arm on a joint-space lattice, tick by tick, through an episode's legs.

The lattice is ``PARK + h (i, j)`` over the integers (the joints are real numbers: the plane, not
the torus), with ``h = v dt / s`` for the joint speed limit ``v`` and ``s`` cells per tick. In one
tick a joint moves at most ``v dt = s h``: the cells reachable at tick ``k + 1`` are those within
``s`` cells (max-norm) of a cell reachable at tick ``k``, that are free at ``k + 1`` (a box
dilation, then an intersection). With this ``h`` the dilation is exact in both senses:

- *lattice motions*: from a lattice point, the lattice points within ``s`` cells are exactly those
  the speed limit lets the arm reach in one tick;
- *any motion*: a configuration within ``h / 2`` (max-norm) of cell ``c`` moves in one tick to a
  configuration within ``h / 2`` of a cell at most ``s`` cells from ``c`` (``s h + h / 2 =
  (s + 1/2) h``), so the cells that contain some reachable configuration stay covered.

Single configurations off the lattice are *nodes*: the start and the goal of a leg (``GOAL`` is
not a lattice point, and the arm must stop within ``goal_tolerance`` of it). A node and the cells
within ``node_radius`` cells of it are one tick apart.

An episode (:func:`sim.episode.run_episode`) is leg 1 from the PARK node to the GOAL node, a dwell
of ``J`` ticks at GOAL (the ticks at which the controller is ``done`` until the episode's
``rested >= dwell``: :func:`dwell_ticks`), then leg 2 from the GOAL node to the PARK node. A
:class:`Sweep` propagates one :class:`Model` (what "free" means, how near a node is) through both
legs at once: leg 1's arrivals whose dwell is free seed leg 2 ``J`` ticks later
(:mod:`~sim.bench.oracle.witness` backtracks a sweep that kept its sets).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

Box = tuple[int, int, int, int]
"""``(r0, r1, c0, c1)``: lattice cells ``r0 <= i < r1``, ``c0 <= j < c1`` (half-open)."""

FreeCells = Callable[[int, Sequence[Box]], list[NDArray]]
"""``(tick, boxes) -> [(r1 - r0, c1 - c0) bool per box]``: the cells free at ``tick``."""


def dwell_ticks(dt: float, dwell: float) -> int:
    """Done ticks before the next leg starts: ``run_episode`` adds ``dt`` to ``rested`` at every
    done tick (float sums, repeated here) and moves on once ``rested >= dwell``."""
    rested, ticks = 0.0, 0
    while True:
        rested = rested + dt
        ticks += 1
        if rested >= dwell:
            return ticks


@dataclass(frozen=True)
class Lattice:
    """Cells ``origin + h (i, j)``; ``s`` cells per tick at the speed limit.

    Attributes:
        origin: ``(2,)`` the configuration of cell ``(0, 0)`` (rad): PARK.
        h: cell size (rad).
        s: cells per tick (the dilation's radius).
    """

    origin: NDArray
    h: float
    s: int

    def configs(self, cells: NDArray) -> NDArray:
        """``(..., 2)`` configurations of integer cells ``(..., 2)``."""
        return self.origin + self.h * np.asarray(cells, dtype=float)

    def offset(self, q: NDArray) -> NDArray:
        """``(2,)`` the real cell coordinates of configuration ``q``."""
        return (np.asarray(q, dtype=float) - self.origin) / self.h

    def near(self, q: NDArray, radius: float) -> Box:
        """The box of cells within ``radius`` cells (max-norm) of configuration ``q``."""
        g = self.offset(q)
        lo = np.ceil(g - radius).astype(int)
        hi = np.floor(g + radius).astype(int) + 1
        return int(lo[0]), int(hi[0]), int(lo[1]), int(hi[1])


@dataclass(frozen=True)
class Model:
    """What one sweep counts as reachable.

    Attributes:
        name: ``"bound"`` or ``"witness"``.
        free: the cells free at a tick.
        node_free: ``{"park": (T,), "goal": (T,)}`` bool per tick: the node is free.
        node_radius: a cell within this many cells (max-norm) of a node is one tick from it.
        seed_cells: leg 2 may start off the goal node: the first tick of leg 2 also seeds the
            cells near the goal (the last dwell tick's command may move; the bound allows it).
        forbid_targets: no cell within ``tolerance`` of a leg's target (there the controller
            would be done: only the target node arrives).
        keep: store every tick's sets (for :func:`sim.bench.oracle.witness.backtrack`).
    """

    name: str
    free: FreeCells
    node_free: dict[str, NDArray]
    node_radius: float
    seed_cells: bool = False
    forbid_targets: bool = False
    keep: bool = False


@dataclass
class LegSets:
    """One leg's reachable set at one tick: cells in a box, and whether the start node is held."""

    box: Box | None = None
    cells: NDArray = field(default_factory=lambda: np.zeros((0, 0), dtype=bool))
    node: bool = False

    @property
    def empty(self) -> bool:
        """Nothing of the leg is reachable."""
        return self.box is None and not self.node


@dataclass(frozen=True)
class Task:
    """The episode's legs as the sweeps see them (ticks ``0 .. n_ticks``).

    Attributes:
        park, goal: ``(2,)`` configurations (rad); leg 1 is park -> goal, leg 2 goal -> park.
        n_ticks: the episode's ticks; an arrival counts at ticks ``<= n_ticks - 1``.
        dwell: :func:`dwell_ticks`.
        tolerance: the goal test ``|q - goal|_inf < tolerance`` (rad).
    """

    park: NDArray
    goal: NDArray
    n_ticks: int
    dwell: int
    tolerance: float


def _dilate(cells: NDArray, s: int) -> NDArray:
    """``cells`` padded by ``s`` and dilated by the ``(2 s + 1)^2`` box (max-norm ball)."""
    n0, n1 = cells.shape
    rows = np.zeros((n0 + 2 * s, n1), dtype=bool)
    for d in range(2 * s + 1):
        rows[d : d + n0] |= cells
    out = np.zeros((n0 + 2 * s, n1 + 2 * s), dtype=bool)
    for d in range(2 * s + 1):
        out[:, d : d + n1] |= rows
    return out


def _union(a: Box | None, b: Box | None) -> Box | None:
    if a is None:
        return b
    if b is None:
        return a
    return min(a[0], b[0]), max(a[1], b[1]), min(a[2], b[2]), max(a[3], b[3])


def _clip(a: Box | None, b: Box) -> Box | None:
    if a is None:
        return None
    out = max(a[0], b[0]), min(a[1], b[1]), max(a[2], b[2]), min(a[3], b[3])
    return out if out[0] < out[1] and out[2] < out[3] else None


def _paste(dst: NDArray, dst_box: Box, src: NDArray, src_box: Box) -> None:
    """OR ``src`` (on ``src_box``) into ``dst`` (on ``dst_box``) where they overlap."""
    o = _clip(src_box, dst_box)
    if o is None:
        return
    dst[o[0] - dst_box[0] : o[1] - dst_box[0], o[2] - dst_box[2] : o[3] - dst_box[2]] |= src[
        o[0] - src_box[0] : o[1] - src_box[0], o[2] - src_box[2] : o[3] - src_box[2]
    ]


def _any_in(sets: LegSets, box: Box) -> bool:
    """Some cell of ``sets`` lies in ``box``."""
    o = _clip(sets.box, box)
    if o is None or sets.box is None:
        return False
    b = sets.box
    return bool(sets.cells[o[0] - b[0] : o[1] - b[0], o[2] - b[2] : o[3] - b[2]].any())


def _shrink(cells: NDArray, box: Box) -> tuple[Box | None, NDArray]:
    """The tightest box around the True cells."""
    rows, cols = np.nonzero(cells.any(axis=1))[0], np.nonzero(cells.any(axis=0))[0]
    if not len(rows):
        return None, np.zeros((0, 0), dtype=bool)
    r0, r1, c0, c1 = rows[0], rows[-1] + 1, cols[0], cols[-1] + 1
    return (box[0] + r0, box[0] + r1, box[2] + c0, box[2] + c1), cells[r0:r1, c0:c1]


@dataclass(frozen=True)
class Kept:
    """A stored :class:`LegSets` (cells packed to bits)."""

    box: Box | None
    bits: NDArray
    node: bool

    @classmethod
    def of(cls, sets: LegSets) -> Kept:
        return cls(sets.box, np.packbits(sets.cells, axis=None), sets.node)

    def has(self, cell: tuple[int, int]) -> bool:
        """Cell ``(i, j)`` is in the set."""
        b = self.box
        if b is None or not (b[0] <= cell[0] < b[1] and b[2] <= cell[1] < b[3]):
            return False
        flat = (cell[0] - b[0]) * (b[3] - b[2]) + (cell[1] - b[2])
        return bool((self.bits[flat >> 3] >> (7 - (flat & 7))) & 1)


class Sweep:
    """The forward propagation of one :class:`Model` through an episode's two legs.

    After :meth:`run`, :attr:`final` is the earliest tick at which leg 2 arrives at PARK (with
    a free final dwell when the model asks for it), or None.
    """

    def __init__(self, lattice: Lattice, task: Task, model: Model, final_dwell: bool) -> None:
        self.lattice, self.task, self.model = lattice, task, model
        n, j = task.n_ticks, task.dwell
        self.nodes = ((task.park, task.goal), (task.goal, task.park))  # (start, target) per leg
        self.names = (("park", "goal"), ("goal", "park"))
        r, tol = model.node_radius, task.tolerance / lattice.h
        self.near = [(lattice.near(a, r), lattice.near(b, r)) for a, b in self.nodes]
        self.forbid = [lattice.near(b, tol) for _, b in self.nodes]
        gap = float(np.max(np.abs(lattice.offset(task.park) - lattice.offset(task.goal))))
        self.one_tick = gap <= r  # a node reaches the other in one tick
        self.goal_cell = tuple(float(x) for x in lattice.offset(task.goal))
        self.k = 0
        self.legs = [LegSets(node=bool(model.node_free["park"][0])), LegSets()]
        self.arrived = [np.zeros(n + 1, dtype=bool), np.zeros(n + 1, dtype=bool)]
        self.seeded = np.zeros(n + 1, dtype=bool)
        self.dwell_ok = _runs(model.node_free["goal"], j, n)
        self.final_ok = (
            _runs(model.node_free["park"], j + 1, n, clip=True)
            if final_dwell
            else np.ones(n + 1, dtype=bool)
        )
        self.final: int | None = None
        self.history: list[list[Kept]] = [[Kept.of(s)] for s in self.legs] if model.keep else []
        self.cells_evaluated = 0

    @property
    def done(self) -> bool:
        """An arrival was found, or nothing can arrive any more."""
        if self.final is not None or self.k >= self.task.n_ticks - 1:
            return True
        j, k = self.task.dwell, self.k
        pending = (
            self.arrived[0][max(0, k - j + 1) : k + 1] & self.dwell_ok[max(0, k - j + 1) : k + 1]
        )
        return self.legs[0].empty and self.legs[1].empty and not pending.any()

    def run(self) -> int | None:
        """Step until :attr:`done`; the earliest final arrival tick (or None)."""
        while not self.done:
            self.step()
        return self.final

    def step(self) -> None:
        """Advance every leg from tick ``k`` to ``k + 1``."""
        k = self.k + 1
        j = self.task.dwell
        seed = k - j >= 0 and bool(self.arrived[0][k - j] and self.dwell_ok[k - j])
        self.seeded[k] = seed
        grown = [self._grow(leg, k, seed and leg == 1) for leg in (0, 1)]
        boxes = [b for b, _ in grown if b is not None]
        free = iter(self.model.free(k, boxes) if boxes else [])
        new = []
        for leg, (box, grid) in enumerate(grown):
            cells, out_box = np.zeros((0, 0), dtype=bool), None
            if box is not None:
                grid &= next(free)
                self.cells_evaluated += grid.size
                if self.model.forbid_targets:
                    _paste_false(grid, box, self.forbid[leg])
                out_box, cells = _shrink(grid, box)
            start_free = bool(self.model.node_free[self.names[leg][0]][k])
            held = (self.legs[leg].node or (seed and leg == 1)) and start_free
            new.append(LegSets(out_box, cells, held))
        self.legs = new
        self.k = k
        if self.arrived[1][k] and self.final_ok[k]:
            self.final = k
        if self.model.keep:
            for leg in (0, 1):
                self.history[leg].append(Kept.of(new[leg]))

    def _grow(self, leg: int, k: int, seed: bool) -> tuple[Box | None, NDArray]:
        """Leg ``leg``'s arrival at ``k`` (recorded), and its candidate cells at ``k``: the
        dilated cells of ``k - 1`` and the cells next to a held (or seeded) start node, in a box
        cut to :meth:`_time_box`."""
        prev, model, lat = self.legs[leg], self.model, self.lattice
        t_name = self.names[leg][1]
        near_target = self.near[leg][1]
        near_start: Box | None = self.near[leg][0]
        reached = _any_in(prev, near_target) or (prev.node and self.one_tick)
        if reached and model.node_free[t_name][k]:
            self.arrived[leg][k] = True
        if not (prev.node or (seed and model.seed_cells)):
            near_start = None
        grown = None
        if prev.box is not None:
            s = lat.s
            grown = (prev.box[0] - s, prev.box[1] + s, prev.box[2] - s, prev.box[3] + s)
        box = _clip(_union(grown, near_start), self._time_box(leg, k))
        if box is None:
            return None, np.zeros((0, 0), dtype=bool)
        grid = np.zeros((box[1] - box[0], box[3] - box[2]), dtype=bool)
        if grown is not None:
            _paste(grid, box, _dilate(prev.cells, lat.s), grown)
        if near_start is not None:
            n0, n1 = near_start[1] - near_start[0], near_start[3] - near_start[2]
            _paste(grid, box, np.ones((n0, n1), dtype=bool), near_start)
        return box, grid

    def _time_box(self, leg: int, k: int) -> Box:
        """Cells from which the episode can still end by its last tick (a generous superset)."""
        task, s, r = self.task, self.lattice.s, self.model.node_radius
        left = task.n_ticks - 1 - k
        if leg == 1:
            reach = math.ceil(s * left + r + 1)
            return -reach, reach + 1, -reach, reach + 1
        (g0, g1), d = self.goal_cell, s * (left - task.dwell) + 3 * r + 1
        return (
            math.floor(g0 - (d - abs(g0))), math.ceil(g0 + (d - abs(g0))) + 1,
            math.floor(g1 - (d - abs(g1))), math.ceil(g1 + (d - abs(g1))) + 1,
        )  # fmt: skip


def _paste_false(grid: NDArray, box: Box, cells: Box) -> None:
    o = _clip(cells, box)
    if o is not None:
        grid[o[0] - box[0] : o[1] - box[0], o[2] - box[2] : o[3] - box[2]] = False


def _runs(free: NDArray, length: int, n: int, clip: bool = False) -> NDArray:
    """``(n + 1,)``: ``free[a : a + length]`` is all True (``clip``: cut at tick ``n``; else a run
    past ``n`` is False)."""
    f = np.asarray(free[: n + 1], dtype=np.int64)
    c = np.concatenate(([0], np.cumsum(f)))
    a = np.arange(n + 1)
    end = np.minimum(a + length, n + 1)
    ok = (c[end] - c[a]) == (end - a)
    return ok if clip else ok & (a + length <= n + 1)
