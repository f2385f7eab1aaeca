"""The paper's Bezier-curve trajectory generator for a 2-link planar arm, and an improved variant.

Method (the seed paper, "Methodology"): with A and B the end-effector positions of the start and
goal configurations, the curve's first and last control points are A and B. Two unit vectors
frame the workspace: u along A -> B and v perpendicular to it, toward the origin O (the arm's
base). Obstacle reduction keeps at most four obstacles, those the straight joint-space path from
start to goal collides with; one intermediate control point is placed per kept obstacle at its
centre shifted by k (u + v). The Bernstein-Bezier curve through these control points is sampled
at the trajectory resolution and every sample is mapped to a configuration by inverse kinematics.

What the paper leaves open, and the choices made here:

* **The side of v.** The paper writes "v is perpendicular to u and is oriented toward the origin
  such that v . AO <= 0 and v . BO <= 0". Read literally with AO = O - A (the vector from A to O),
  ``v . (O - A) <= 0`` points v *away* from the origin, contradicting "oriented toward the origin"
  in the same sentence and the rationale that the trajectory "bends around the obstacles towards
  the origin". We read AO as the position of A relative to O, ``A - O``: ``v . A <= 0`` puts v on
  the origin's side of the line AB, as the text intends. Because v is perpendicular to AB,
  ``v . A = v . B``, so the two conditions are one. When the line AB passes through the origin
  (``v . A = 0``) both sides qualify; we take u rotated by +90 degrees.
* **The straight joint-space path** used for obstacle reduction runs from the start to the goal
  as given (joint values are real numbers; the plan must end at the goal, not a turn from it).
  It is sampled so the arm moves at most 0.25 length units between samples (the bubble bound
  ``sum_k R_k |dq_k|``), and an obstacle is kept when its clearance is <= ``margin`` (obstacles
  within half a step of that are decided by ``certify_path`` against them alone). If
  more than four collide, the four deepest penetrations are kept. Kept obstacles are ordered by
  the projection of their centres on u, so the control points follow the direction of travel.
* **k**, "optimally determined" in a thesis we do not have [Fix03], is found by search: the gains
  ``g`` of :data:`GAINS` times the scale ``s = max_i r_i + link_radius + margin`` (r_i the kept
  obstacles' radii), ``k = g s``. All are evaluated together; among the curves that are
  reachable and collision-free when densely sampled, the one with the largest minimum clearance
  ("optimal" in the maximin sense; ties go to the smaller k) is sampled and certified, then the
  next best, until one is certified. With no obstacle kept
  the curve is the straight segment A -> B (degree 1).
* **Elbow branch.** IK uses the goal's elbow branch; the start must be on the same branch (IK of A
  on it reproduces the start), else the paper variant fails.
* **Sampling.** The curve is evaluated at 129 parameters, mapped by IK and unwrapped; the rows
  are placed evenly in the cumulative maximum joint change, then intervals whose largest joint
  step exceeds the resolution are bisected in t. The first row is the start exactly, the last
  the goal exactly, and every row lies on the curve. A curve whose continuous continuation ends
  at the goal plus whole turns (the curve winds around the base, or the goal is given a turn
  away) is rejected, and so is one with a point outside the reachable annulus
  ``|l1 - l2| <= r <= l1 + l2``.
* **Verification.** The piecewise-linear joint-space path through the rows must pass
  :func:`elastic.planners.certify.certify_path`; a failing segment is bisected on the curve (up to
  eight
  times) before the candidate is abandoned.

``variant="improved"`` (the default) tries the paper's candidates first and then, in order:
control points for *all* colliding obstacles plus those the chord A -> B hits (and a virtual
obstacle at the base when the chord crosses the unreachable inner disc), with per-obstacle offsets
``k_i = g (r_i + link_radius + margin)`` in six directions ``±u ± v``, ``±v`` and with each point
pushed away from the chord on its own side; one more round adding the obstacles hit by the least
colliding of those curves; and finally a joint-space Bezier fallback (cubics from start to the
goal, bent perpendicular to the straight line). The fallback also covers start and goal on
different elbow branches, and goals given whole turns away. Every candidate is checked
vectorised, in batches.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import ClassVar, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from bezier import paper_compiled, tracked
from bezier.candidates import BATCH, DENSE, BezierPlan, PlanContext, batches
from bezier.ik_types import IKParams
from bezier.reduction import (
    MAX_PAPER_OBSTACLES,
    anchor,
    frame,
    order_along,
    reduce_by_depth,
    straight_depth,
)
from elastic.errors import InCollisionError, InputError, PlanningError, UnknownOptionError
from elastic.geometry.angles import wrap_angle
from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Scene
from elastic.planners.trajectory import Trajectory
from elastic.validate import check_resolution_deg, planner_endpoints, positive

VARIANTS: tuple[str, ...] = ("paper", "improved")


class _Query(NamedTuple):
    """A workspace query: end effector ``a`` at the start, ``b`` at the goal (``(2,)`` each),
    the paper's unit frame ``u, v`` (:func:`bezier.reduction.frame`) and the elbow branch of the
    2-link IK ("" for n != 2: the curve is tracked)."""

    a: NDArray
    b: NDArray
    u: NDArray
    v: NDArray
    elbow: str


GAINS: tuple[float, ...] = (
    0.5,
    1.0,
    1.5,
    2.0,
    2.5,
    3.0,
    4.0,
    5.0,
    6.0,
    8.0,
    10.0,
    12.0,
    16.0,
    20.0,
)
"""Multipliers of the offset scale tried for k, smallest deformation first."""
_JOINT_LEVELS = (0.0, 0.5, 1.0, 1.5, 2.0, 3.0)  # rad, bend magnitudes of the joint fallback


class BezierPlanner:
    """The paper's Bezier-curve planner (see the module docstring for the method).

    Args:
        arm: a :class:`~elastic.geometry.arm.PlanarArm`. Two links: the closed-form IK (the paper's
            method); any other number: curves tracked by the IK of :mod:`bezier.ik`
            (:mod:`bezier.tracked`).
        resolution_deg: the largest change of any joint between consecutive rows (degrees, in
            ``elastic.RESOLUTION_DEG_RANGE``, [0.5, 90]).
        variant: "paper" (the method as published, k found by search) or "improved" (a superset
            that succeeds more often; the default).
        margin: clearance every point of the path must keep (length units, >= 0).
        ik: the tracking IK's tunables (n != 2; default :class:`~bezier.ik_types.IKParams`); its
            ``max_step`` is capped at ``resolution / iterations``.
    """

    warm_start: ClassVar[bool] = True  # run once before serving (elastic.control.plan_service)

    def __init__(
        self,
        arm: PlanarArm,
        resolution_deg: float = 5.0,
        variant: str = "improved",
        margin: float = 0.0,
        ik: IKParams | None = None,
    ) -> None:
        if not isinstance(arm, PlanarArm):
            raise InputError(f"BezierPlanner needs a PlanarArm, got {arm!r}")
        if ik is not None and not isinstance(ik, IKParams):
            raise InputError(f"ik must be an IKParams, got {type(ik).__name__}")
        if variant not in VARIANTS:
            raise UnknownOptionError("variant", variant, VARIANTS)
        res = check_resolution_deg(resolution_deg)
        self.arm = arm
        self.resolution_deg = res
        self.resolution = float(np.radians(res))
        self.variant = variant
        self.margin = positive(margin, "margin", allow_zero=True)
        base = IKParams() if ik is None else ik
        # Each tracked point moves no joint more than the resolution: every iteration at most
        # resolution / iterations.
        step = min(base.max_step, self.resolution / base.iterations)
        self.ik = dataclasses.replace(base, max_step=step)

    def __repr__(self) -> str:
        return (
            f"BezierPlanner({self.arm!r}, resolution_deg={self.resolution_deg}, "
            f"variant={self.variant!r}, margin={self.margin})"
        )

    def plan(self, start: ArrayLike, goal: ArrayLike, scene: Scene) -> Trajectory:
        """A certified collision-free trajectory from ``start`` to ``goal`` (``(2,)``, rad).

        Its first row is ``start`` and its last ``goal``, both exactly as given.

        Raises:
            InputError: a configuration that is not a finite ``(2,)`` array or beyond the joint
                bounds (``elastic.MAX_JOINT_ANGLE``, ``elastic.MAX_JOINT_TRAVEL``), or
                not a Scene.
            InCollisionError: start or goal closer than ``margin`` to an obstacle.
            PlanningError: no candidate curve gave a certified trajectory (the reason says why).
        """
        return self.plan_detailed(start, goal, scene).trajectory

    def plan_detailed(self, start: ArrayLike, goal: ArrayLike, scene: Scene) -> BezierPlan:
        """As :meth:`plan`, returning the curve and the candidate that produced it."""
        q0, q1 = planner_endpoints(start, goal, self.arm.n)
        if not isinstance(scene, Scene):
            raise InputError(f"scene must be a Scene, got {type(scene).__name__}")
        fast = paper_compiled.paper_plan(
            self.arm, self.resolution, self.margin, q0, q1, scene, GAINS
        )
        if fast is not None:  # the paper's stage, compiled; anything else below
            return fast
        ctx = PlanContext(self.arm, self.resolution, self.margin, q0, q1, scene)
        clear = ctx.obs.clearance(np.stack((q0, q1)), exact_below=ctx.exact_below)
        for name, q, c in (("start", q0, clear[0]), ("goal", q1, clear[1])):
            if not c > self.margin:  # NaN counts as collision
                raise InCollisionError(
                    f"{name} {q.tolist()} has clearance {c:.6g} <= margin {self.margin}"
                )
        if np.array_equal(q0, q1):
            traj = Trajectory(q0[None])
            return BezierPlan(traj, "joint", np.stack((q0, q0)), np.zeros(1), (), np.zeros(0), "")
        improved = self.variant == "improved"
        if self.arm.n == 2:
            plan = self._workspace(ctx, paper=True, improved=improved)
            if plan is None and improved:
                plan = self._joint(ctx)
        else:  # tracking is costly: the cheap joint-space curves before the improved families
            plan = self._workspace(ctx, paper=True, improved=False)
            if plan is None and improved:
                plan = self._joint(ctx) or self._workspace(ctx, paper=False, improved=True)
        if plan is None:
            reasons = "; ".join(dict.fromkeys(ctx.reasons)) or "no candidate curve was found"
            raise PlanningError(f"Bezier planner ({self.variant}) failed: {reasons}")
        return plan

    # --- candidate families -----------------------------------------------------------------

    def _workspace(self, ctx: PlanContext, paper: bool, improved: bool) -> BezierPlan | None:
        """The workspace families: the chord (n != 2, improved variant) and the paper's curves
        when ``paper``, the improved families when ``improved``."""
        arm, q0, q1 = self.arm, ctx.start, ctx.goal
        a, b = arm.end_effector(np.stack((q0, q1)))
        elbow = ""  # n != 2: the curve is tracked from the start, no branch to choose
        if arm.n == 2:
            elbow = arm.elbow_of(q1)
            q_a, _ = ctx.ik(a, elbow)
            if np.abs(wrap_angle(q_a - q0)).max() > 1e-6:
                ctx.reasons.append(
                    f"start is not on the goal's elbow branch ({elbow!r}); "
                    "a workspace curve cannot join them"
                )
                return None
        try:
            u, v = frame(a - ctx.base, b - ctx.base)
        except InputError:
            ctx.reasons.append("start and goal end effectors coincide")
            return None
        lr = _widest_link(arm) + self.margin
        query = _Query(a, b, u, v, elbow)

        if paper and arm.n != 2 and self.variant == "improved":  # the null space may do
            chord_meta = [((), np.zeros(0))]
            plan = tracked.try_tracked(ctx, self.ik, np.stack((a, b))[None], chord_meta, "chord")
            if plan is not None:
                return plan

        # The paper: at most four obstacles, one shared k along u + v.
        depth = straight_depth(ctx.obs, ctx.scene, q0, q1, self.margin)
        kept = reduce_by_depth(ctx.scene, depth, u, MAX_PAPER_OBSTACLES, self.margin)
        anchors = [anchor(ctx.scene, i) for i in kept]
        scale = max((r for _, r in anchors), default=0.0) + lr
        gains = GAINS if kept else (0.0,)
        dirs = np.array([[1.0, 1.0]] * len(kept)).reshape(-1, 2)
        if paper:
            batch = [(dirs, np.full(len(kept), g * scale)) for g in gains]
            plan = self._try_workspace(ctx, query, kept, batch, "paper")
            if plan is not None or not improved:
                return plan

        # Improved: all colliding obstacles, those the chord hits, the inner disc if crossed.
        chord = np.linspace(0.0, 1.0, DENSE)[:, None] * (b - a) + a
        everything = set(reduce_by_depth(ctx.scene, depth, u, None, self.margin))
        if arm.n == 2:
            q_chord, reach = ctx.ik(chord, elbow)
            reachable = bool(reach.all())
            if ctx.obs.m:
                hit = (
                    ctx.obs.per_obstacle(q_chord, exact_below=ctx.exact_below).min(axis=0)
                    <= self.margin
                )
                everything |= {int(i) for i in np.flatnonzero(hit)}
        else:
            reachable = tracked.chord_reachable(ctx, chord)
            everything |= tracked.chord_hits(ctx.scene, chord, lr)
        base = [] if reachable else [-1]
        for stage in ("all-obstacles", "added-obstacles"):
            idx = order_along(ctx.scene, tuple(sorted(everything)), u) + tuple(base)
            if not idx:
                return None
            plan = self._improved_family(ctx, query, idx, stage)
            if plan is not None:
                return plan
            new = self._hit_by_best(ctx) - everything
            if not new:
                return None
            everything |= new
        return None

    def _hit_by_best(self, ctx: PlanContext) -> set[int]:
        """Obstacles hit by the least-colliding reachable curve of the last batch (n = 2), or
        by any tracked curve that collided (n != 2)."""
        if self.arm.n != 2:
            return set(ctx.hits)
        _, q_dense, reach, clear = ctx.last
        if not reach.any() or ctx.obs.m == 0:
            return set()
        best = int(np.argmax(np.where(reach, clear.min(axis=-1), -np.inf)))
        per = ctx.obs.per_obstacle(q_dense[best], exact_below=ctx.exact_below).min(axis=0)
        return {int(i) for i in np.flatnonzero(per <= self.margin)}

    def _improved_family(
        self, ctx: PlanContext, query: _Query, idx: tuple[int, ...], stage: str
    ) -> BezierPlan | None:
        """The improved variant's control polygons around the obstacles ``idx`` (the module
        docstring): offsets ``k_i = g (r_i + link_radius + margin)`` along ``±u ± v``, ``±v``, and
        with each point pushed away from the chord on its own side, for every gain ``g``."""
        lr = _widest_link(self.arm) + self.margin
        anchors = [anchor(ctx.scene, i, ctx.r_in) for i in idx]
        scale = np.array([r for _, r in anchors]) + lr
        side = np.array([-np.sign(float((c - query.a) @ query.v)) or 1.0 for c, _ in anchors])
        m = len(idx)
        patterns = [
            np.tile(d, (m, 1)) for d in ((1, 1), (1, -1), (0, 1), (0, -1), (-1, 1), (-1, -1))
        ]
        patterns += [np.stack((np.full(m, su), side), axis=1) for su in (1.0, 0.0)]
        cands = [(d, g * scale) for g in GAINS for d in patterns]
        for batch in batches(cands):
            plan = self._try_workspace(ctx, query, idx, batch, stage)
            if plan is not None:
                return plan
        return None

    def _try_workspace(
        self,
        ctx: PlanContext,
        query: _Query,
        idx: tuple[int, ...],
        batch: list[tuple[NDArray, NDArray]],
        stage: str,
    ) -> BezierPlan | None:
        """Control polygons ``A, c_i + k_i (alpha_i u + beta_i v), B`` for the ``(dirs (m, 2),
        k (m,))`` pairs of ``batch`` (``c_i``: obstacle ``idx[i]``'s anchor)."""
        a, b, u, v, elbow = query
        centers = np.array([anchor(ctx.scene, i, ctx.r_in)[0] for i in idx]).reshape(-1, 2)
        d = np.array([dd for dd, _ in batch]).reshape(len(batch), len(idx), 2)
        k = np.array([kk for _, kk in batch]).reshape(len(batch), len(idx))
        offsets = k[..., None] * (d[..., :1] * u + d[..., 1:] * v)  # (K, m, 2)
        inner = centers + offsets
        ends = np.broadcast_to(np.stack((a, b)), (len(batch), 2, 2))
        control = np.concatenate((ends[:, :1], inner, ends[:, 1:]), axis=1)
        meta = [(idx, k[j]) for j in range(len(batch))]
        if self.arm.n != 2:
            return tracked.try_tracked(ctx, self.ik, control, meta, stage)
        return ctx.try_candidates(control, meta, "workspace", elbow, stage)

    def _joint(self, ctx: PlanContext) -> BezierPlan | None:
        """Cubic joint-space curves from the start to the goal, bent sideways: inner control
        points ``q0 + dq/3 + x w``, ``q0 + 2 dq/3 + y w`` per perpendicular ``w`` and bend."""
        q0, e = ctx.start, ctx.goal
        dq = e - q0
        per = [(w, _bend_pairs(_JOINT_LEVELS if w.any() else (0.0,))) for w in _perpendiculars(dq)]
        w_all = np.concatenate([np.broadcast_to(w, (len(p), w.size)) for w, p in per])
        k_all = np.concatenate([p for _, p in per])
        control = np.empty((len(k_all), 4, dq.size))
        control[:, 0] = q0
        control[:, 1] = q0 + dq / 3 + k_all[:, :1] * w_all
        control[:, 2] = q0 + 2 * dq / 3 + k_all[:, 1:] * w_all
        control[:, 3] = e
        for i in range(0, len(control), BATCH):
            meta = [((), kk) for kk in k_all[i : i + BATCH]]
            plan = ctx.try_candidates(control[i : i + BATCH], meta, "joint", "", "joint")
            if plan is not None:
                return plan
        return None


@functools.lru_cache(maxsize=8)
def _bend_pairs(levels: tuple[float, ...]) -> NDArray:
    """``(P, 2)`` the bends ``(x, y)`` level by level: those in ``{-level, 0, level}^2`` with
    ``max(|x|, |y|) = level``, sorted (read-only)."""
    rows = [
        p
        for lv in levels
        for p in sorted({(x, y) for x in (-lv, 0.0, lv) for y in (-lv, 0.0, lv)
                         if max(abs(x), abs(y)) == lv})
    ]  # fmt: skip
    out = np.array(rows, dtype=float).reshape(-1, 2)
    out.setflags(write=False)
    return out


def _perpendiculars(dq: NDArray) -> list[NDArray]:
    """Unit joint-space directions perpendicular to ``dq (n,)``: for n = 2 the +90 degree
    rotation (the paper's arm, unchanged); otherwise an orthonormal basis of the complement (for
    n = 1 none: a zero direction, the straight line alone)."""
    if dq.size == 1:  # no room to bend: the straight line only
        return [np.zeros(1)]
    if dq.size == 2:
        return [np.array([-dq[1], dq[0]]) / np.linalg.norm(dq)]
    basis = np.linalg.svd(dq[None] / np.linalg.norm(dq))[2]  # (n, n), row 0 along dq
    return list(basis[1:])


def _widest_link(arm: PlanarArm) -> float:
    """The largest link radius (length units)."""
    return float(np.max(arm.link_radii))
