"""Our RRT-Connect (Kuffner & LaValle 2000) in joint space, with certified motions.

Two trees grow from start and goal. Each round one tree extends toward a uniform sample by at most
``range`` (rad, Euclidean in joint space) and the other tries to connect to the new node along the
straight segment from its nearest node, keeping the certified part as one new node (a greedy
connect); the trees swap roles. A motion is accepted up to the end of its certified
prefix: the segment is cut into pieces no joint of which changes by more than the resolution, the
clearance is computed at every cut in one batched call, and piece ``j`` is certified by the
static bubble bound of :func:`elastic.planners.certify.certify_motion` (duration 0, Quinlan &
Khatib 1993)

    sum_k R_k |dq_k| < rho_j + rho_{j+1}          (rho = clearance - margin),

with failing pieces bisected (:class:`elastic.planners.segments.SegmentChecker`, compiled where
the kernels apply); the prefix ends before the first piece not certified. So every tree edge is
collision-free between its ends.

The sampling box is the window of :mod:`elastic.planners.grid_graph` (start and goal's span with
``WINDOW_MARGIN`` to spare per joint), cut to the limits of limited joints: a limited joint is an
interval, never wrapped, and a plan ends at the goal as given. The generator is seeded, so a plan
is deterministic; the budget is a number of rounds, not a time. The path is shortcut, resampled
to the resolution and certified with :func:`elastic.planners.certify.certify_path` before it is
returned.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from elastic.errors import InputError, PlanningError
from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Scene
from elastic.planners.certify import certify_path
from elastic.planners.grid_graph import WINDOW_MARGIN
from elastic.planners.segments import SegmentChecker, shortcut
from elastic.validate import check_resolution_deg, positive

RANGE_FRACTION = 0.2
"""``range`` is this fraction of the sampling box's diagonal (OMPL's default for RRT-Connect)."""


class _Tree:
    """Nodes ``(K, n)``, their parents and clearances (less the margin), and per node the cuts
    strictly between its parent and it (``(m, n)``, parent first): the ends of the pieces its
    edge was certified in, kept so the path can be certified in the same pieces."""

    def __init__(self, root: NDArray, rho: float, capacity: int) -> None:
        self.q = np.empty((capacity, len(root)))
        self.parent = np.empty(capacity, dtype=np.int64)
        self.rho = np.empty(capacity)
        self.via: list[NDArray] = [np.zeros((0, len(root)))]
        self.q[0], self.parent[0], self.rho[0], self.size = root, -1, rho, 1

    def nearest(self, q: NDArray) -> int:
        d = self.q[: self.size] - q
        return int(np.argmin(np.einsum("ij,ij->i", d, d)))

    def add(self, q: NDArray, parent: int, rho: float, via: NDArray) -> int:
        k = self.size
        self.q[k], self.parent[k], self.rho[k] = q, parent, rho
        self.via.append(via)
        self.size += 1
        return k

    def branch(self, k: int) -> NDArray:
        """``(m, n)`` the nodes and cuts from ``k`` back to the root."""
        out = []
        while k >= 0:
            out += [self.q[k][None], self.via[k][::-1]]
            k = int(self.parent[k])
        return np.vstack(out)


class RRTConnect:
    """RRT-Connect with certified motions (module docstring), the planner contract.

    Args:
        arm: the robot.
        resolution_deg: the largest joint change between certified cuts and between output rows
            (degrees, in ``elastic.RESOLUTION_DEG_RANGE``).
        margin: required clearance (length units, >= 0).
        seed: the generator's seed (an integer >= 0).
        max_rounds: extend-and-connect rounds before giving up (>= 1).
    """

    def __init__(
        self,
        arm: PlanarArm,
        resolution_deg: float = 5.0,
        margin: float = 0.0,
        seed: int = 0,
        max_rounds: int = 5000,
    ) -> None:
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise InputError(f"seed must be an integer >= 0, got {seed!r}")
        if isinstance(max_rounds, bool) or not isinstance(max_rounds, (int, np.integer)):
            raise InputError(f"max_rounds must be an integer >= 1, got {max_rounds!r}")
        if max_rounds < 1:
            raise InputError(f"max_rounds must be an integer >= 1, got {max_rounds!r}")
        if not isinstance(arm, PlanarArm):
            raise InputError(f"arm must be a PlanarArm, got {type(arm).__name__}")
        self.arm, self.seed = arm, int(seed)
        self.margin = positive(margin, "margin", allow_zero=True)
        self.step = math.radians(check_resolution_deg(resolution_deg))
        self.max_rounds = int(max_rounds)

    def box(self, start: NDArray, goal: NDArray) -> tuple[NDArray, NDArray]:
        """``(lo, hi)`` the sampling box (rad): the window, cut to the joint limits."""
        lower, upper = (self.arm.lower, self.arm.upper)
        lo = np.maximum(np.minimum(start, goal) - WINDOW_MARGIN, lower)
        hi = np.minimum(np.maximum(start, goal) + WINDOW_MARGIN, upper)
        return lo, hi

    def plan(self, start: NDArray, goal: NDArray, scene: Scene) -> NDArray:
        """Rows ``(K, n)`` of a certified path from ``start`` exactly to ``goal`` exactly.

        ``start`` and ``goal`` are validated, collision-free and within the limits (the caller's
        checks). Raises :class:`PlanningError` when no path is found within ``max_rounds``.
        """
        arm, margin = self.arm, self.margin
        check = SegmentChecker(arm, scene, margin)
        ends = check.rho(np.vstack((start, goal)))
        rows = self._connect(start, goal, ends, check)
        if rows is None:
            rows = self._search(start, goal, ends, check)
        rows = shortcut(check, rows)
        rows[0], rows[-1] = start, goal
        cert = certify_path(arm, scene, rows, margin=margin)
        if not cert.ok:  # every edge was certified; this would be a bug, never return it
            raise PlanningError(f"internal: RRT-Connect path failed certification at {cert}")
        return rows

    def _connect(
        self, qa: NDArray, qb: NDArray, ends: NDArray, check: SegmentChecker
    ) -> NDArray | None:
        """``[qa, qb]`` when the direct segment is certified, else None."""
        ok = check.free(qa[None], qb[None], ends[:1], ends[1:2])
        return np.vstack((qa, qb)) if ok[0] else None

    def _prefix(
        self, check: SegmentChecker, qa: NDArray, rho_a: float, qb: NDArray
    ) -> tuple[NDArray, float, bool, NDArray]:
        """The certified prefix of ``qa -> qb``: ``(its end, rho there, reached qb, the cuts
        strictly between qa and the end)``."""
        span = float(np.max(np.abs(qb - qa)))
        cuts = max(1, math.ceil(span / self.step - 1e-12))
        frac = np.arange(1, cuts + 1) / cuts
        pts = qa + frac[:, None] * (qb - qa)
        pts[-1] = qb
        rho = check.rho(pts)
        starts = np.vstack((qa, pts[:-1]))
        ok = check.free(starts, pts, np.concatenate(([rho_a], rho[:-1])), rho)
        bad = np.flatnonzero(~ok)
        if not bad.size:
            return qb, float(rho[-1]), True, pts[:-1]
        j = int(bad[0])
        if j == 0:
            return qa, rho_a, False, pts[:0]
        return pts[j - 1], float(rho[j - 1]), False, pts[: j - 1]

    def _search(
        self, start: NDArray, goal: NDArray, ends: NDArray, check: SegmentChecker
    ) -> NDArray:
        rng = np.random.default_rng(self.seed)
        lo, hi = self.box(start, goal)
        reach = RANGE_FRACTION * float(np.linalg.norm(hi - lo))
        cap = 2 * self.max_rounds + 2
        trees = [_Tree(start, float(ends[0]), cap), _Tree(goal, float(ends[1]), cap)]
        for r in range(self.max_rounds):
            a, b = trees[r % 2], trees[1 - r % 2]
            q_rand = rng.uniform(lo, hi)
            i = a.nearest(q_rand)
            d = q_rand - a.q[i]
            dist = float(np.linalg.norm(d))
            target = q_rand if dist <= reach else a.q[i] + d * (reach / dist)
            q_new, rho_new, _, via = self._prefix(check, a.q[i], float(a.rho[i]), target)
            if np.array_equal(q_new, a.q[i]):
                continue
            k = a.add(q_new, i, rho_new, via)
            j = b.nearest(q_new)
            q_b, rho_b, reached, via = self._prefix(check, b.q[j], float(b.rho[j]), q_new)
            if reached:
                path = np.vstack((a.branch(k)[::-1], via[::-1], b.branch(j)))
                return path if r % 2 == 0 else path[::-1]
            if not np.array_equal(q_b, b.q[j]):
                b.add(q_b, j, rho_b, via)
        raise PlanningError(
            f"RRT-Connect found no certified path in {self.max_rounds} rounds (seed {self.seed}, "
            f"resolution {math.degrees(self.step):g} deg, margin {self.margin:g})"
        )
