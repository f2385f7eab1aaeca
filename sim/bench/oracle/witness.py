"""The earliest-arrival witness of a sweep: backtracked through its stored reachable sets.

From the final arrival at PARK backwards, each tick picks a predecessor in the stored sets of the
tick before (:class:`~sim.bench.oracle.reach.Kept`): a cell within ``s`` cells (preferring the
previous move's direction, then staying), or the leg's start node; leg 2's start node leads back,
through the dwell at GOAL, to leg 1's arrival. Every set of a sweep holds only states reachable
from the start, so a predecessor always exists.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sim.bench.oracle.reach import Sweep


@dataclass(frozen=True)
class Path:
    """A lattice witness: one configuration per tick.

    Attributes:
        configs: ``(T, 2)`` the configuration at ticks ``0 .. T - 1`` (rad): leg 1, the dwell at
            GOAL, leg 2, the dwell at PARK (cut at the episode's last tick).
        arrivals: the ticks at which leg 1 and leg 2 reach their goal.
    """

    configs: NDArray
    arrivals: tuple[int, int]


State = tuple[int, str, tuple[int, int]]
"""``(leg, "cell" | "node", cell)`` of a backtracked tick (the cell is unused for a node)."""


def backtrack(sweep: Sweep) -> Path:
    """The earliest-arrival witness of a finished sweep whose model kept its sets (module
    docstring).

    Raises:
        ValueError: the sweep found no arrival or kept no sets.
    """
    if sweep.final is None or not sweep.history:
        raise ValueError("backtrack needs a finished sweep with an arrival and kept sets")
    hist = sweep.history
    f, j = sweep.final, sweep.task.dwell
    states: dict[int, State] = {}
    state = _arrival_pred(sweep, 1, f)
    k = f - 1
    arrival1 = -1
    move = (0, 0)
    while k > 0:
        states[k] = state
        leg, kind, cell = state
        if kind == "node" and leg == 1 and not hist[1][k - 1].node:
            assert sweep.seeded[k], "leg 2's node must be held or seeded"
            arrival1 = k - j
            for t in range(arrival1, k):
                states[t] = (0, "goal", (0, 0))
            state, k = _arrival_pred(sweep, 0, arrival1), arrival1 - 1
            continue
        if kind == "node":
            state = (leg, "node", (0, 0))
        else:
            state, move = _cell_pred(sweep, leg, k, cell, move)
        k -= 1
    configs = _configs(sweep, states, f, arrival1)
    return Path(configs, (arrival1, f))


def _arrival_pred(sweep: Sweep, leg: int, k: int) -> State:
    """The state at ``k - 1`` from which leg ``leg`` reaches its target at ``k``."""
    lat, r = sweep.lattice, sweep.model.node_radius
    target = sweep.nodes[leg][1]
    prev = sweep.history[leg][k - 1]
    box = lat.near(target, r)
    g = lat.offset(target)
    order = sorted(
        ((i, jj) for i in range(box[0], box[1]) for jj in range(box[2], box[3])),
        key=lambda c: (max(abs(c[0] - g[0]), abs(c[1] - g[1])), c),
    )
    for c in order:
        if prev.has(c):
            return (leg, "cell", c)
    if prev.node:
        return (leg, "node", (0, 0))
    raise AssertionError(f"no predecessor of leg {leg + 1}'s arrival at tick {k}")


def _cell_pred(
    sweep: Sweep, leg: int, k: int, cell: tuple[int, int], move: tuple[int, int]
) -> tuple[State, tuple[int, int]]:
    """A predecessor at ``k - 1`` of ``cell`` at ``k``, and the move it makes."""
    s = sweep.lattice.s
    prev = sweep.history[leg][k - 1]
    offsets = [(a, b) for a in range(-s, s + 1) for b in range(-s, s + 1)]
    offsets.sort(key=lambda d: (d != move, d != (0, 0), max(abs(d[0]), abs(d[1])), d))
    for d in offsets:
        c = (cell[0] - d[0], cell[1] - d[1])
        if prev.has(c):
            return (leg, "cell", c), d
    start = sweep.nodes[leg][0]
    lat, r = sweep.lattice, sweep.model.node_radius
    near = lat.near(start, r)
    if prev.node and near[0] <= cell[0] < near[1] and near[2] <= cell[1] < near[3]:
        return (leg, "node", (0, 0)), (0, 0)
    raise AssertionError(f"no predecessor of cell {cell} of leg {leg + 1} at tick {k}")


def _configs(sweep: Sweep, states: dict[int, State], f: int, arrival1: int) -> NDArray:
    """The witness's configuration per tick, through the final dwell."""
    task, lat = sweep.task, sweep.lattice
    end = min(f + task.dwell, task.n_ticks)
    out = np.empty((end + 1, 2))
    out[0] = task.park
    for t in range(1, end + 1):
        if t >= f:
            out[t] = task.park
            continue
        leg, kind, cell = states[t]
        if kind == "goal":
            out[t] = task.goal
        elif kind == "node":
            out[t] = sweep.nodes[leg][0]
        else:
            out[t] = lat.configs(np.array(cell))
    return out
