"""The OMPL planner's validity checks: a compiled one-state clearance and the bubble certificate.

OMPL calls its validity checker once per state and its motion validator once per motion, from C++,
with one state at a time. A batched numpy kernel
(:class:`~elastic.geometry.clearance.ClearanceKernel`) costs about 15 us per call whatever the
batch, so the callback measures one state by the compiled kernel of
:mod:`elastic.planners.ompl_kernels` (one numba call, 1-2 us for the paper's arm among a few
obstacles, the dispatch most of it), the package's one capsule distance
(:mod:`elastic.geometry.distance_kernels`): for link k from ``a_k`` along ``e_k = l_k (cos
theta_k, sin theta_k)`` (``theta_k`` the sum of the joint angles up to k,
:mod:`elastic.geometry.kinematics`) and link radius ``r_l``,

- circle ``(c, r)``: ``|c - a_k - s e_k| - r - r_l``, ``s = clip((c - a_k) . e_k / l_k^2, 0, 1)``
  (:func:`elastic.geometry.primitives.segment_circle`);
- convex polygon: the signed distance between the centreline and the polygon minus ``r_l``
  (:func:`elastic.geometry.primitives.segment_polygon_xy`): apart, the least of the end points
  to the edges and the vertices to the segment; overlapping (no separating axis), minus the
  penetration depth.

:meth:`ScalarClearance.clearance` is ``Scene.clearance`` (to rounding). Anything not finite, in
the scene or in ``q``, gives ``nan``, which every test here counts as collision. Without the
compiled kernels (numba absent or switched off) each state is measured by ``Scene.clearance``.

:meth:`ScalarClearance.certify` is :func:`elastic.planners.certify.certify_path` on one straight
motion, in scalar arithmetic: with ``D = sum_k R_k |dq_k|``
(:func:`elastic.planners.certify.bubble_bound`, Quinlan & Khatib 1993) a piece ``[f_a, f_b]`` of
the motion is free when ``D (f_b - f_a) < rho_a + rho_b``; pieces that fail are bisected, breadth
first, to ``max_depth`` levels. So an accepted motion is collision-free between its samples too.

The obstacles are measured relative to the arm's base, each link with its own radius. An arm that
checks self-collision is measured by ``Scene.clearance`` per state instead (the one-state kernel
has no self-distance).

Every test keeps ``TIE_MARGIN`` (length units) to spare: the one-state kernel (obstacles moved by
the base) and the batched kernel round differently, so a state this module calls free has
positive clearance for :meth:`elastic.geometry.scene.Scene.clearance` as well.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from elastic import jit
from elastic.errors import InputError
from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Circle, Scene

TIE_MARGIN = 1e-9
"""Clearance (length units) a state must exceed to be free here: far above the rounding
difference between this module's kernel and the batched one (about 1e-14 at the paper's scale)."""

MEMO_SIZE = 20_000
"""Configurations whose clearance :meth:`ScalarClearance.certify` remembers (then it starts over):
about 3 MB for two joints, more than a plan of the benchmarks visits (hundreds to thousands)."""

_MODULE: list[Any] = []


def _kernels() -> Any:
    """:mod:`elastic.planners.ompl_kernels`, imported on first use (it imports numba)."""
    if not _MODULE:
        from elastic.planners import ompl_kernels as _kernels_ompl

        _MODULE.append(_kernels_ompl)
    return _MODULE[0]


class ScalarClearance:
    """The clearance of ``arm`` in a static ``scene``, one configuration at a time.

    Built once per plan (a few microseconds per obstacle); the obstacles are read as they are now
    (velocities ignored, as in :class:`~elastic.planners.ompl_planner.OmplPlanner`).
    Configurations are sequences of ``n`` floats (rad): what an OMPL state's ``s[0], ...,
    s[n-1]`` give.

    Attributes:
        clearance: ``q -> float``, the arm's signed clearance (length units, module docstring);
            ``nan`` for anything not finite.
        free: ``q -> bool``, ``clearance(q) > TIE_MARGIN``.
        reach: ``(n,)`` the lever arms ``R_k`` of :attr:`elastic.geometry.arm.PlanarArm.reach`.
    """

    def __init__(self, arm: PlanarArm, scene: Scene) -> None:
        self.n = arm.n
        self.reach = tuple(float(r) for r in arm.reach)
        self._memo: dict[tuple[float, ...], float] = {}
        self.clearance: Callable[[Sequence[float]], float] = _nowhere_clear
        self.free: Callable[[Sequence[float]], bool] = _nowhere_free
        if not all(np.isfinite(a).all() for a in scene.packed[:-1]):  # nan: collision everywhere
            return
        if arm.self_collision or not jit.compiled():  # the scene's own clearance
            self.clearance = _scene_clearance(arm, scene)
        else:
            self.clearance = _compiled_clearance(arm, scene)
        self.free = _free_fn(self.clearance)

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


def _scene_clearance(arm: PlanarArm, scene: Scene) -> Callable[[Sequence[float]], float]:
    """``q -> Scene.clearance`` (nan for a malformed or non-finite ``q``)."""

    def clearance(q: Sequence[float]) -> float:
        _check_length(q, arm.n)
        qa = np.asarray(q, dtype=float)
        return float(scene.clearance(arm, qa)) if np.all(np.isfinite(qa)) else math.nan

    return clearance


def _free_fn(clearance: Callable[[Sequence[float]], float]) -> Callable[[Sequence[float]], bool]:
    """``q -> clearance(q) > TIE_MARGIN`` (nan is not free)."""

    def free(q: Sequence[float]) -> bool:
        return clearance(q) > TIE_MARGIN

    return free


def _compiled_clearance(arm: PlanarArm, scene: Scene) -> Callable[[Sequence[float]], float]:
    """``q -> clearance`` by :func:`elastic.planners.ompl_kernels.clearance`, the obstacles
    moved by ``-base``."""
    kernel: Any = _kernels().clearance  # a numba dispatcher
    n = arm.n
    links = np.ascontiguousarray(np.stack((arm.lengths, arm.link_radii), axis=-1), dtype=float)
    discs, sat = _relative_obstacles(arm, scene)

    def clearance(q: Sequence[float]) -> float:
        if len(q) != n:
            _check_length(q, n)
        return float(kernel(np.array(q, dtype=float), links, discs, sat))

    return clearance


def _relative_obstacles(arm: PlanarArm, scene: Scene) -> tuple[NDArray, NDArray]:
    """``(discs (Mc, 3), sat (9, Mp, V))``: the circles (centre, radius) and the polygons'
    separating-axis data, relative to the arm's base."""
    from elastic.geometry import distance_kernels as _kernels_distance

    base = np.asarray(arm.base, dtype=float)
    circles = [o for o in scene.obstacles if isinstance(o, Circle)]
    polygons = [o for o in scene.obstacles if not isinstance(o, Circle)]
    discs = np.array([(*(np.asarray(o.center) - base), o.radius) for o in circles], float)
    discs = np.ascontiguousarray(discs.reshape(-1, 3))
    if not polygons:
        return discs, np.zeros((9, 0, 1))
    verts = scene.packed.polygon_vertices - base
    sat = _kernels_distance.prepare_sat(np.ascontiguousarray(verts, dtype=float))
    return discs, np.ascontiguousarray(np.stack(sat))
