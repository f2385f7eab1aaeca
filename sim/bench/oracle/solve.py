"""The oracle of one episode: the optimistic bound and the padded witness on the joint lattice.

Both are :class:`~sim.bench.oracle.reach.Sweep` runs over the recorded obstacle future
(:mod:`~sim.bench.oracle.future`) on the lattice ``PARK + h Z^2``, ``h = v dt / s``
(:class:`OracleParams`: ``s`` cells per tick; ``v`` the joint speed limit, ``dt`` the tick). They
differ in what a free cell is. With ``r`` the world's link radius, ``l1, l2`` the link lengths,
and the bubble bound of :mod:`elastic.planners.certify` per link (a point of link 1 moves at most
``l1 |dq1|``, a point of link 2 at most ``(l1 + l2) |dq1| + l2 |dq2|``):

- **bound** (``oracle_feasible``): a cell is blocked only when its centre's link ``k`` overlaps an
  obstacle by more than the cell's bubble ``B_k`` (``B_1 = l1 h / 2``, ``B_2 = (l1 + 2 l2) h /
  2``): then every configuration of the cell touches it. A contact-free run has every tick's
  configuration free at that tick (pymunk detects contacts at its substeps, which include the
  ticks, and until the first contact the obstacles move as recorded), so it stays in the cells
  this sweep keeps: when the sweep never arrives, no controller within the speed limit succeeds.
  No time step, resolution or padding enters this argument; the resolution only decides how
  often the bound is loose (it calls feasible what no controller can do: an obstacle that blocks
  a cell only together with another, what happens between ticks, and everything after the last
  arrival, are ignored). The goal and PARK are balls of radius ``goal_tolerance``. What the
  argument assumes, and "up to the resolution" leaves: every controller moves each joint at most
  ``v dt`` per tick and is done exactly when ``|q - goal|_inf < GOAL_TOLERANCE`` (the campaign
  records ``joint_speed_max``); a contact is an overlap deeper than ``slack`` at a substep; the
  obstacles of a run without contact move as recorded (bitwise in every episode tested, not
  proven for pymunk's broad phase in general).
- **witness** (``oracle_success`` after the replay): a cell (or node) is free when each link's
  clearance exceeds half the certificate of one tick's step, ``(D_k + v_max dt) / 2`` (``D_k`` the
  bubble of a step of ``v dt`` per joint, ``v_max`` the fastest obstacle), plus the elbow's chord
  deviation for link 2: every step between two free states then passes
  :func:`elastic.planners.certify.certify_path`'s test ``D + v_max dt < rho_a + rho_b``. The sweep
  keeps
  its sets, and :func:`~sim.bench.oracle.witness.backtrack` extracts the earliest-arrival path.
  The padding does not cover an obstacle that moves faster than its nominal speed within a tick
  (an elastic collision between obstacles, before the world restores the speeds): the replay in
  the real world, not the padding, is the proof.

Both tests get ``slack`` (length units) in their own favourable direction, for rounding.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from bezier.paper import GOAL, PARK
from elastic.errors import InputError
from elastic.geometry.arm import PlanarArm
from sim.bench.oracle.future import ObstacleFuture, record_future
from sim.bench.oracle.occupancy import config_meets, link1_intervals, meets
from sim.bench.oracle.reach import Box, Lattice, Model, Sweep, Task, dwell_ticks
from sim.bench.oracle.shapes import ShapeBatch, batch
from sim.bench.oracle.witness import Path, backtrack
from sim.bench.strategies.base import GOAL_TOLERANCE
from sim.episode import EpisodeConfig, make_arm

PROBE = 0.25
"""Fraction of the episode's ticks after which a witness sweep without a leg-1 arrival lets the
bound's sweep run first (cost only: the verdicts do not depend on it)."""


@dataclass(frozen=True)
class OracleParams:
    """The oracle's tunables.

    Attributes:
        cells_per_tick: ``s`` (integer >= 1): lattice cells a joint crosses per tick at the speed
            limit; the cell is ``h = v dt / s``. More cells tighten the bound (its bubble
            ``~h``) at ``s^2`` times the cost; the witness's padding does not depend on it.
        slack: length units (>= 0) given to each test for rounding.
        always_bound: run the bound's sweep even when a witness exists (its earliest arrival is
            then a lower bound on any controller's); by default it runs only without a witness,
            since every state of the witness's sweep is one of the bound's.
    """

    cells_per_tick: int = 1
    slack: float = 1e-6
    always_bound: bool = False

    def __post_init__(self) -> None:
        s = self.cells_per_tick
        if isinstance(s, bool) or not isinstance(s, int) or s < 1:
            raise InputError(f"cells_per_tick must be an integer >= 1, got {s!r}")
        if not (isinstance(self.slack, (int, float)) and 0 <= self.slack < 1e-2):
            raise InputError(f"slack must be in [0, 0.01) length units, got {self.slack!r}")


@dataclass(frozen=True)
class Solution:
    """What the oracle found for one episode.

    Attributes:
        feasible: the bound's sweep arrived (False: no controller within the speed limit can
            succeed).
        bound_ticks: the bound's earliest arrival ticks ``(leg 1, leg 2)`` (lower bounds on any
            controller's; None where it never arrives), or None when the bound did not run
            (:attr:`OracleParams.always_bound`).
        witness: the padded witness path (one configuration per tick), or None.
        lattice: the lattice both sweeps used.
        cells: lattice cells tested, bound and witness.
        seconds: wall time of the recording and both sweeps (s; wall clock).
    """

    feasible: bool
    bound_ticks: tuple[int | None, int | None] | None
    witness: Path | None
    lattice: Lattice
    cells: tuple[int, int]
    seconds: float


def bubbles(arm: PlanarArm, dq: float) -> NDArray:
    """``(n,)``: the most a point of each link moves when every joint moves by at most ``dq``
    (rad): link k's far end is at most ``l_j + ... + l_k`` from joint ``j <= k``, so the bound is
    ``dq sum_{j <= k} (l_j + ... + l_k)`` (the bubble bound of :mod:`elastic.planners.certify`, per
    link):
    ``l1 dq`` and ``(l1 + 2 l2) dq`` for two links."""
    lengths = np.asarray(arm.lengths, dtype=float)
    lever = [[float(lengths[j : k + 1].sum()) for j in range(k + 1)] for k in range(arm.n)]
    return np.array([sum(row) for row in lever]) * dq


def _shapes(future: ObstacleFuture, margins: NDArray) -> tuple[ShapeBatch, ShapeBatch]:
    """Each link's obstacles grown by ``link_radius + margins[link]``."""
    grown = future.link_radius + margins
    pair = tuple(batch(future.radii, future.local_vertices, float(m)) for m in grown)
    return pair[0], pair[1]


def _model(
    name: str,
    arm: PlanarArm,
    future: ObstacleFuture,
    lattice: Lattice,
    cell_margins: NDArray,
    node_margins: NDArray,
    **kw: object,
) -> Model:
    cells, nodes = _shapes(future, cell_margins), _shapes(future, node_margins)
    o, h = lattice.origin, lattice.h
    link1 = link1_intervals(arm, cells[0], future.positions)  # every tick at once

    def free(k: int, boxes: Sequence[Box]) -> list[NDArray]:
        at_k = (link1[0][k], link1[1][k])
        return [~m for m in meets(arm, cells, future.positions[k], o, h, boxes, at_k)]

    node_free = {
        key: ~config_meets(arm, nodes, future.positions, q)
        for key, q in (("park", np.asarray(PARK, float)), ("goal", np.asarray(GOAL, float)))
    }
    return Model(name, free, node_free, **kw)  # type: ignore[arg-type]


def _sweeps(
    lattice: Lattice, task: Task, witness: Model, bound: Model, always: bool
) -> tuple[Sweep, Sweep | None]:
    """The witness's sweep, and the bound's when it is needed (or ``always``).

    Every state of the witness's sweep is one of the bound's, so a witness makes the bound's
    verdict feasible: the bound runs only without one. When leg 1 has no witness arrival after
    :data:`PROBE` of the episode, the bound runs first, and the witness goes on only if the
    bound arrives (an infeasible episode's witness sweep would otherwise run to the end).
    """
    w = Sweep(lattice, task, witness, final_dwell=True)
    probe = PROBE * task.n_ticks
    while not w.done and (w.k < probe or w.arrived[0].any()):
        w.step()
    b = None
    if not w.done:
        b = Sweep(lattice, task, bound, final_dwell=False)
        if b.run() is not None:
            w.run()
    if b is None and (w.final is None or always):
        b = Sweep(lattice, task, bound, final_dwell=False)
        b.run()
    return w, b


def _first(flags: NDArray) -> int | None:
    hits = np.flatnonzero(flags)
    return int(hits[0]) if len(hits) else None


def solve(
    config: EpisodeConfig, params: OracleParams | None = None, future: ObstacleFuture | None = None
) -> Solution:
    """The oracle of ``config``'s episode (module docstring): record, bound, witness.

    Args:
        config: the episode (its arm, speed limit, ticks, dwell; two legs, as the campaign's).
        params: the oracle's tunables.
        future: the obstacles' recorded motion (default: :func:`record_future` of ``config``;
            give one recorded from a hand-made world to solve that world). Its ``dt`` must be
            the config's.
    """
    p = OracleParams() if params is None else params
    if config.legs != 2:
        raise InputError(f"the oracle solves the campaign's two legs, got legs={config.legs}")
    t0 = time.perf_counter()
    arm = make_arm(config)
    future = record_future(config) if future is None else future
    if future.dt != config.dt or future.n_ticks < config.n_ticks:
        raise InputError(
            f"the future ({future.n_ticks} ticks of {future.dt} s) does not cover the episode "
            f"({config.n_ticks} ticks of {config.dt} s)"
        )
    s, dt, v = p.cells_per_tick, config.dt, float(config.max_joint_speed)
    lattice = Lattice(np.asarray(PARK, dtype=float), v * dt / s, s)
    task = Task(
        np.asarray(PARK, dtype=float), np.asarray(GOAL, dtype=float), config.n_ticks,
        dwell_ticks(dt, float(config.dwell)), GOAL_TOLERANCE,
    )  # fmt: skip
    tol = GOAL_TOLERANCE
    bound = _model(
        "bound", arm, future, lattice,
        -bubbles(arm, lattice.h / 2) - p.slack, -bubbles(arm, tol) - p.slack,
        node_radius=s + 0.5 + tol / lattice.h, seed_cells=True,
    )  # fmt: skip
    l1 = float(arm.lengths[0])
    pad = 0.5 * (bubbles(arm, v * dt) + future.max_speed * dt)
    pad = pad + np.array([0.0, l1 * (v * dt) ** 2 / 8.0]) + p.slack
    witness = _model(
        "witness", arm, future, lattice, pad, pad,
        node_radius=float(s), forbid_targets=True, keep=True,
    )  # fmt: skip
    w, b = _sweeps(lattice, task, witness, bound, p.always_bound)
    path = backtrack(w) if w.final is not None else None
    return Solution(
        feasible=path is not None or (b is not None and b.final is not None),
        bound_ticks=None if b is None else (_first(b.arrived[0]), b.final),
        witness=path,
        lattice=lattice,
        cells=(0 if b is None else b.cells_evaluated, w.cells_evaluated),
        seconds=time.perf_counter() - t0,
    )
