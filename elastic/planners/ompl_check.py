"""The OMPL planner's validity checks: a closed-form scalar clearance and the bubble certificate.

OMPL calls its validity checker once per state and its motion validator once per motion, from C++,
with one state at a time. A batched numpy kernel
(:class:`~elastic.geometry.clearance.ClearanceKernel`)
costs about 15 us per call whatever the batch, so the textbook callback is scalar: forward
kinematics of the links and a closed-form distance per link and obstacle, a few dozen float
operations in plain Python with :mod:`math` (1-3 us for the paper's arm among 1-4 discs).

Geometry, for link k from ``a_k`` along ``e_k = l_k (cos theta_k, sin theta_k)`` (``theta_k`` the
sum of the joint angles up to k, :mod:`elastic.geometry.arm`) and link radius ``r_l``:

- circle ``(c, r)``: ``|c - a_k - s e_k| - r - r_l``, ``s = clip((c - a_k) . e_k / l_k^2, 0, 1)``
  (:func:`elastic.geometry.primitives.segment_circle`);
- convex polygon: the distance between the centreline and the polygon minus ``r_l``. Apart, the
  least of the end points to the edges and the vertices to the segment (the closest pair of two
  disjoint convex sets involves a vertex of one of them); they intersect when no axis separates
  them, the candidates being the polygon's edge normals (both end points beyond one edge) and the
  segment's normal (every vertex strictly on one side): the separating axis theorem. A polygon is
  measured only when its bounding disc (centroid, farthest vertex) could be the nearest obstacle.

:meth:`ScalarClearance.clearance` is exact where it is positive; for an overlapping polygon it is
``-r_l`` (the distance 0 minus the link radius), not the penetration depth. Anything not finite,
in the scene or in ``q``, gives ``nan``, which every test here counts as collision.

:meth:`ScalarClearance.certify` is :func:`elastic.planners.certify.certify_path` on one straight
motion, in
scalar arithmetic: with ``D = sum_k R_k |dq_k|`` (:func:`elastic.planners.certify.bubble_bound`,
Quinlan &
Khatib 1993) a piece ``[f_a, f_b]`` of the motion is free when ``D (f_b - f_a) < rho_a + rho_b``;
pieces that fail are bisected, breadth first, to ``max_depth`` levels. So an accepted motion is
collision-free between its samples too.

The obstacles are measured relative to the arm's base, each link with its own radius. An arm that
checks self-collision is measured by ``Scene.clearance`` per state instead (the closed form has
no self-distance).

Every test keeps ``TIE_MARGIN`` (length units) to spare: the closed form and the numpy kernel
round differently, so a state this module calls free has positive clearance for
:meth:`elastic.geometry.scene.Scene.clearance` as well.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import NamedTuple

import numpy as np

from elastic.errors import InputError
from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Circle, Scene

TIE_MARGIN = 1e-9
"""Clearance (length units) a state must exceed to be free here: far above the rounding
difference between this closed form and the numpy kernel (about 1e-14 at the paper's scale)."""

MEMO_SIZE = 20_000
"""Configurations whose clearance :meth:`ScalarClearance.certify` remembers (then it starts over):
about 3 MB for two joints, more than a plan of the benchmarks visits (hundreds to thousands)."""

_Edge = tuple[float, float, float, float, float, float, float, float]
"""``(vx, vy, wx, wy, 1/|w|^2, nx, ny, n . v)``: vertex v, edge vector w to the next vertex, the
outward unit normal n and the edge line's offset."""


def _polygon_edges(vertices: Sequence[Sequence[float]]) -> tuple[_Edge, ...]:
    """The edges of a counter-clockwise convex polygon ``(V, 2)`` as :data:`_Edge` tuples."""
    pts = [(float(x), float(y)) for x, y in vertices]
    out = []
    for (vx, vy), (ux, uy) in zip(pts, pts[1:] + pts[:1], strict=True):
        wx, wy = ux - vx, uy - vy
        length = math.hypot(wx, wy)
        nx, ny = wy / length, -wx / length  # outward for CCW vertices
        out.append((vx, vy, wx, wy, 1.0 / (length * length), nx, ny, nx * vx + ny * vy))
    return tuple(out)


def _segment_polygon(
    ax: float, ay: float, ex: float, ey: float, inv_l2: float, edges: tuple[_Edge, ...]
) -> float:
    """Distance between the segment ``a -> a + e`` and a convex polygon (0 when they intersect).

    ``inv_l2 = 1 / |e|^2``; ``edges`` from :func:`_polygon_edges`.
    """
    bx, by = ax + ex, ay + ey
    best = math.inf
    separated = left = right = False
    for vx, vy, wx, wy, inv_w2, nx, ny, off in edges:
        if nx * ax + ny * ay > off and nx * bx + ny * by > off:
            separated = True  # both end points beyond this edge
        rx, ry = vx - ax, vy - ay
        side = ex * ry - ey * rx
        if side > 0.0:
            left = True
        elif side < 0.0:
            right = True
        s = (rx * ex + ry * ey) * inv_l2  # the vertex against the segment
        s = 1.0 if s > 1.0 else (0.0 if s < 0.0 else s)
        dx, dy = rx - s * ex, ry - s * ey
        d2 = dx * dx + dy * dy
        for px, py in ((ax, ay), (bx, by)):  # the end points against the edge
            ux, uy = px - vx, py - vy
            t = (ux * wx + uy * wy) * inv_w2
            t = 1.0 if t > 1.0 else (0.0 if t < 0.0 else t)
            gx, gy = ux - t * wx, uy - t * wy
            g2 = gx * gx + gy * gy
            if g2 < d2:
                d2 = g2
        if d2 < best:
            best = d2
    if not separated and left == right:  # no axis separates them (left == right == False: none)
        return 0.0
    return math.sqrt(best)


class ScalarClearance:
    """Closed-form clearance of ``arm`` in a static ``scene``, one configuration at a time.

    Built once per plan (a few microseconds per obstacle); the obstacles are read as they are now
    (velocities ignored, as in :class:`~elastic.planners.ompl_planner.OmplPlanner`). Configurations
    are
    sequences of ``n`` floats (rad): what an OMPL state's ``s[0], ..., s[n-1]`` give.

    Attributes:
        clearance: ``q -> float``, the arm's clearance (length units), exact where positive
            (see the module docstring); ``nan`` for anything not finite.
        free: ``q -> bool``, ``clearance(q) > TIE_MARGIN``, stopping at the first obstacle
            closer than that.
        reach: ``(n,)`` the lever arms ``R_k`` of :attr:`elastic.geometry.arm.PlanarArm.reach`.
    """

    def __init__(self, arm: PlanarArm, scene: Scene) -> None:
        radii = [float(r) for r in arm.link_radii]
        bx, by = (float(v) for v in arm.base)  # obstacles relative to the base
        self.n = arm.n
        self.reach = tuple(float(r) for r in arm.reach)
        numbers = [*radii]
        discs, polys = [], []
        for o in scene.obstacles:
            cx, cy = float(o.center[0]) - bx, float(o.center[1]) - by
            r = float(o.radius)  # the disc itself, or the polygon's bounding disc
            numbers += [cx, cy, r]
            if isinstance(o, Circle):
                discs.append((cx, cy, r))
            else:
                verts = (o.vertices - (bx, by)).tolist()
                numbers += [v for xy in verts for v in xy]
                polys.append((cx, cy, r, _polygon_edges(verts)))
        links = tuple(
            _Link(
                float(length), 1.0 / float(length) ** 2, lr,
                tuple((cx, cy, r + lr) for cx, cy, r in discs),
                tuple((cx, cy, r + lr, edges) for cx, cy, r, edges in polys),
            )
            for length, lr in zip(arm.lengths, radii, strict=True)
        )  # fmt: skip
        self._memo: dict[tuple[float, ...], float] = {}
        self.clearance: Callable[[Sequence[float]], float] = _nowhere_clear
        self.free: Callable[[Sequence[float]], bool] = _nowhere_free
        if not all(math.isfinite(v) for v in numbers):  # nan counts as collision: everywhere
            return
        if arm.self_collision:  # not in the closed form: the scene's own clearance
            self.clearance = _scene_clearance(arm, scene)
            self.free = _scene_free(self.clearance)
            return
        self.clearance = _clearance_fn(links)
        self.free = _free_fn(links)

    def certify(self, q_a: Sequence[float], q_b: Sequence[float], max_depth: int = 10) -> bool:
        """True when the straight motion ``q_a -> q_b`` is certified free (module docstring).

        The verdict of ``certify_path(arm, scene, [q_a, q_b], max_depth=max_depth).ok`` with
        ``TIE_MARGIN`` to spare: both ends and every bisection point must have clearance above it,
        and a piece ``[f_a, f_b]`` passes when ``D (f_b - f_a) < rho_a + rho_b`` (the rho less the
        margin). Pieces still failing after ``max_depth`` halvings fail the motion. The clearances
        of the last :data:`MEMO_SIZE` or so configurations are remembered: a planner checks many
        motions from the same tree node, and the simplifier checks motions again.
        """
        remembered = self._remembered
        rho_a, rho_b = remembered(tuple(q_a)), remembered(tuple(q_b))
        if not (rho_a > 0.0 and rho_b > 0.0):  # nan fails
            return False
        dq = [b - a for a, b in zip(q_a, q_b, strict=True)]
        bound = sum([r * abs(d) for r, d in zip(self.reach, dq, strict=True)])
        if bound < rho_a + rho_b:
            return True
        pairs = tuple(zip(q_a, dq, strict=True))
        queue = [(0.0, 1.0, rho_a, rho_b, 0)]  # pieces (f_a, f_b, rho_a, rho_b, depth)
        for f_a, f_b, rho_a, rho_b, depth in queue:  # breadth first: the queue grows behind
            if bound * (f_b - f_a) < rho_a + rho_b:
                continue
            if depth == max_depth:
                return False
            f_m = 0.5 * (f_a + f_b)
            rho_m = remembered(tuple([a + f_m * d for a, d in pairs]))
            if not rho_m > 0.0:
                return False
            depth += 1
            queue.append((f_a, f_m, rho_a, rho_m, depth))
            queue.append((f_m, f_b, rho_m, rho_b, depth))
        return True

    def _remembered(self, q: tuple[float, ...]) -> float:
        """``clearance(q) - TIE_MARGIN``, from the memo when ``q`` was seen."""
        memo = self._memo
        rho = memo.get(q)
        if rho is None:
            if len(memo) >= MEMO_SIZE:
                memo.clear()
            rho = memo[q] = self.clearance(q) - TIE_MARGIN
        return rho


def _check_length(q: Sequence[float], n: int) -> None:
    """Raise InputError unless ``q`` holds ``n`` joint values."""
    if len(q) != n:
        raise InputError(f"a configuration of this arm has {n} joint values, got {len(q)}")


def _nowhere_clear(q: Sequence[float]) -> float:
    return math.nan


def _nowhere_free(q: Sequence[float]) -> bool:
    return False


class _Link(NamedTuple):
    """One link and the obstacles as it sees them (each grown by its radius ``lr``)."""

    length: float
    inv_l2: float  # 1 / length^2
    lr: float
    discs: tuple[tuple[float, float, float], ...]  # (cx, cy, r + lr)
    polys: tuple[tuple[float, float, float, tuple[_Edge, ...]], ...]  # bounding disc, edges


def _scene_clearance(arm: PlanarArm, scene: Scene) -> Callable[[Sequence[float]], float]:
    """``q -> Scene.clearance`` (nan for a malformed or non-finite ``q``)."""

    def clearance(q: Sequence[float]) -> float:
        _check_length(q, arm.n)
        qa = np.asarray(q, dtype=float)
        return float(scene.clearance(arm, qa)) if np.all(np.isfinite(qa)) else math.nan

    return clearance


def _scene_free(clearance: Callable[[Sequence[float]], float]) -> Callable[[Sequence[float]], bool]:
    def free(q: Sequence[float]) -> bool:
        return clearance(q) > TIE_MARGIN

    return free


def _clearance_fn(links: tuple[_Link, ...]) -> Callable[[Sequence[float]], float]:
    """The closure ``q -> clearance`` for the given links and obstacles (module docstring)."""
    cos, sin, sqrt, inf, nan = math.cos, math.sin, math.sqrt, math.inf, math.nan

    def clearance(q: Sequence[float]) -> float:
        x = y = theta = 0.0
        best = inf
        try:
            for (length, inv_l2, lr, circles, polygons), q_k in zip(links, q, strict=True):
                theta += q_k
                ex, ey = length * cos(theta), length * sin(theta)
                for cx, cy, rr in circles:
                    wx, wy = cx - x, cy - y
                    s = (wx * ex + wy * ey) * inv_l2
                    s = 1.0 if s > 1.0 else (0.0 if s < 0.0 else s)
                    dx, dy = wx - s * ex, wy - s * ey
                    d = sqrt(dx * dx + dy * dy) - rr
                    if d < best:
                        best = d
                for cx, cy, rr, edges in polygons:
                    wx, wy = cx - x, cy - y
                    s = (wx * ex + wy * ey) * inv_l2
                    s = 1.0 if s > 1.0 else (0.0 if s < 0.0 else s)
                    dx, dy = wx - s * ex, wy - s * ey
                    if sqrt(dx * dx + dy * dy) - rr < best:  # the bounding disc could be nearer
                        d = _segment_polygon(x, y, ex, ey, inv_l2, edges) - lr
                        if d < best:
                            best = d
                x += ex
                y += ey
        except ValueError:  # math.cos of an infinite angle, or q of the wrong length
            _check_length(q, len(links))
            return nan
        return best if theta - theta == 0.0 else nan  # a nan or infinite joint: nan

    return clearance


def _free_fn(links: tuple[_Link, ...]) -> Callable[[Sequence[float]], bool]:
    """The closure ``q -> clearance(q) > TIE_MARGIN``, in squared distances for the circles."""
    cos, sin = math.cos, math.sin
    margin = TIE_MARGIN
    grown = tuple(
        (
            link.length,
            link.inv_l2,
            link.lr + margin,
            tuple((cx, cy, (rr + margin) ** 2) for cx, cy, rr in link.discs),
            tuple((cx, cy, (rr + margin) ** 2, edges) for cx, cy, rr, edges in link.polys),
        )
        for link in links
    )

    def free(q: Sequence[float]) -> bool:
        x = y = theta = 0.0
        try:
            for (length, inv_l2, need, discs, bounds), q_k in zip(grown, q, strict=True):
                theta += q_k
                ex, ey = length * cos(theta), length * sin(theta)
                for cx, cy, rr2 in discs:
                    wx, wy = cx - x, cy - y
                    s = (wx * ex + wy * ey) * inv_l2
                    s = 1.0 if s > 1.0 else (0.0 if s < 0.0 else s)
                    dx, dy = wx - s * ex, wy - s * ey
                    if not dx * dx + dy * dy > rr2:  # nan fails
                        return False
                for cx, cy, rr2, edges in bounds:
                    wx, wy = cx - x, cy - y
                    s = (wx * ex + wy * ey) * inv_l2
                    s = 1.0 if s > 1.0 else (0.0 if s < 0.0 else s)
                    dx, dy = wx - s * ex, wy - s * ey
                    if not dx * dx + dy * dy > rr2:  # inside the bounding disc: measure
                        if not _segment_polygon(x, y, ex, ey, inv_l2, edges) > need:
                            return False
                x += ex
                y += ey
        except ValueError:  # math.cos of an infinite angle, or q of the wrong length
            _check_length(q, len(links))
            return False
        return theta - theta == 0.0  # a nan or infinite joint is not free

    return free
