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
* **The straight joint-space path** used for obstacle reduction is the shortest one,
  ``start -> start + wrap_angle(goal - start)`` (each joint difference wrapped into (-pi, pi]).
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
  step exceeds the resolution are bisected in t. The first row is the start exactly, the last is
  ``goal + 2 pi m`` (m integer, the continuous continuation), and every row lies on the curve.
  A curve point outside the reachable annulus ``|l1 - l2| <= r <= l1 + l2`` rejects the candidate.
* **Verification.** The piecewise-linear joint-space path through the rows must pass
  :func:`elastic.certify.certify_path`; a failing segment is bisected on the curve (up to eight
  times) before the candidate is abandoned.

``variant="improved"`` (the default) tries the paper's candidates first and then, in order:
control points for *all* colliding obstacles plus those the chord A -> B hits (and a virtual
obstacle at the base when the chord crosses the unreachable inner disc), with per-obstacle offsets
``k_i = g (r_i + link_radius + margin)`` in six directions ``±u ± v``, ``±v`` and with each point
pushed away from the chord on its own side; one more round adding the obstacles hit by the least
colliding of those curves; and finally a joint-space Bezier fallback (cubics from start to each
of the four nearest 2 pi images of the goal, the paper's four ways around the torus, bent
perpendicular to the straight line). The fallback also covers start and goal on different elbow
branches. Every candidate is checked vectorised, in batches.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from bezier.curve import bernstein
from elastic._validate import as_config, as_float_array, positive
from elastic.angles import TWO_PI, wrap_angle
from elastic.arm import PlanarArm
from elastic.certify import bubble_bound, certify_path
from elastic.clearance import ClearanceKernel
from elastic.errors import InCollisionError, InputError, PlanningError, UnknownOptionError
from elastic.scene import Scene
from elastic.trajectory import Trajectory

VARIANTS: tuple[str, ...] = ("paper", "improved")
MAX_PAPER_OBSTACLES = 4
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

_DENSE = 129  # curve parameters per candidate for the reachability / collision pre-check
_REDUCE_STEP = 0.25  # length units the arm moves between samples of the straight path
_MAX_BISECT = 40  # rounds of halving over-long row intervals
_MAX_REFINE = 8  # rounds of bisecting a segment certify_path rejects
_BATCH = 48  # candidates evaluated together
_JOINT_LEVELS = (0.0, 0.5, 1.0, 1.5, 2.0, 3.0)  # rad, bend magnitudes of the joint fallback


class BezierPlan(NamedTuple):
    """A successful plan and how it was made.

    Attributes:
        trajectory: the rows ``(N, 2)``, start to goal.
        space: "workspace" (an end-effector curve mapped by IK) or "joint" (the fallback).
        control: ``(m + 2, 2)`` control points: end-effector positions (length units) for
            "workspace", joint angles (rad) for "joint".
        t: ``(N,)`` curve parameter of each row.
        obstacles: indices into ``scene.obstacles`` of the obstacles control points were placed
            for, in control-point order (-1 marks the virtual obstacle at the base).
        k: ``(m,)`` the scalar k_i of each intermediate control point ``c_i + k_i (alpha_i u +
            beta_i v)`` (the paper: alpha = beta = 1); for "joint", the two sideways bends (rad).
        stage: which candidate family succeeded ("paper", "all-obstacles", "joint", ...).
    """

    trajectory: Trajectory
    space: str
    control: NDArray
    t: NDArray
    obstacles: tuple[int, ...]
    k: NDArray
    stage: str


def frame(a: ArrayLike, b: ArrayLike) -> tuple[NDArray, NDArray]:
    """The paper's unit vectors ``(u, v)``, each ``(2,)``, for end-effector positions A and B.

    ``u = (B - A) / |B - A|``; v is u rotated by +90 degrees, flipped so ``v . A <= 0`` (v points
    to the origin's side of the line AB; see the module docstring for why ``v . AO <= 0`` means
    this). When the line passes through the origin the +90 degree rotation is kept.

    Raises:
        InputError: A and B coincide (u is undefined).
    """
    pa = as_float_array(a, "A", (2,))
    pb = as_float_array(b, "B", (2,))
    d = pb - pa
    norm = float(np.hypot(*d))
    if norm < 1e-12 * max(1.0, float(np.abs(pa).max())):
        raise InputError(f"A and B coincide ({pa.tolist()}); the direction u is undefined")
    u = d / norm
    v = np.array([-u[1], u[0]])
    if float(v @ pa) > 1e-12 * max(1.0, float(np.hypot(*pa))):
        v = -v
    return u, v


def straight_path(arm: PlanarArm, start: NDArray, goal: NDArray) -> NDArray:
    """``(S, n)`` samples of the shortest straight joint path, <= ``_REDUCE_STEP`` apart."""
    dq = wrap_angle(goal - start)
    count = int(np.clip(np.ceil(float(bubble_bound(arm, dq)) / _REDUCE_STEP), 1, 2000)) + 1
    return start + np.linspace(0.0, 1.0, count)[:, None] * dq


def reduce_obstacles(
    arm: PlanarArm,
    scene: Scene,
    start: ArrayLike,
    goal: ArrayLike,
    u: ArrayLike,
    *,
    limit: int | None = MAX_PAPER_OBSTACLES,
    margin: float = 0.0,
) -> tuple[int, ...]:
    """The paper's obstacle reduction: obstacles the straight joint path collides with.

    Args:
        arm, scene: the robot and the obstacles.
        start, goal: configurations ``(2,)`` (rad).
        u: ``(2,)`` the unit vector from A to B; the result is ordered by ``center . u``.
        limit: keep at most this many, the deepest penetrations (None keeps all).
        margin: an obstacle closer than this (length units) counts as colliding.

    Returns:
        Indices into ``scene.obstacles``, ordered along u.
    """
    q0 = as_config(start, arm.n, "start")
    q1 = as_config(goal, arm.n, "goal")
    depth = _straight_depth(scene.kernel(arm), scene, q0, q1, margin)
    return _reduce(scene, depth, u, limit, margin)


def _straight_depth(
    obs: ClearanceKernel, scene: Scene, start: NDArray, goal: NDArray, margin: float
) -> NDArray:
    """``(M,)`` each obstacle's clearance along the shortest straight joint path.

    Sampled so the arm moves at most ``_REDUCE_STEP`` between samples; an obstacle whose sampled
    clearance is within half a step of ``margin`` (where sampling could miss a contact) is
    decided by :func:`certify_path` against that obstacle alone, and reported at ``margin`` when
    it cannot be certified.
    """
    if obs.m == 0:
        return np.zeros(0)
    path = straight_path(obs.arm, start, goal)
    depth = obs.per_obstacle(path).min(axis=0)
    for i in np.flatnonzero((depth > margin) & (depth <= margin + _REDUCE_STEP / 2)):
        one = Scene([scene.obstacles[i]])
        if not certify_path(obs.arm, one, path, margin=margin).ok:
            depth[i] = margin
    return depth


def _reduce(
    scene: Scene, depth: NDArray, u: ArrayLike, limit: int | None, margin: float
) -> tuple[int, ...]:
    hit = np.flatnonzero(depth <= margin)
    if limit is not None and hit.size > limit:
        hit = hit[np.argsort(depth[hit], kind="stable")[:limit]]
    return _order_along(scene, tuple(int(i) for i in hit), np.asarray(u, dtype=float))


def _order_along(scene: Scene, idx: tuple[int, ...], u: NDArray) -> tuple[int, ...]:
    proj = [float(_anchor(scene, i)[0] @ u) for i in idx]
    return tuple(idx[j] for j in np.argsort(proj, kind="stable"))


def _anchor(scene: Scene, i: int, inner: float = 0.0) -> tuple[NDArray, float]:
    """Centre and radius a control point is placed relative to (-1: the base's inner disc)."""
    if i < 0:
        return np.zeros(2), inner
    o = scene.obstacles[i]
    return np.asarray(o.center, dtype=float), float(o.radius)


class _Context:
    """Everything one ``plan`` call shares between its candidate families."""

    def __init__(self, planner: BezierPlanner, start: NDArray, goal: NDArray, scene: Scene) -> None:
        self.arm = planner.arm
        self.res = planner.resolution
        self.margin = planner.margin
        self.start, self.goal, self.scene = start, goal, scene
        self.obs = scene.kernel(self.arm)
        self.exact_below = self.margin + 1.0
        self.l1, self.l2 = (float(x) for x in self.arm.lengths)
        self.r_in, self.r_out = abs(self.l1 - self.l2), self.l1 + self.l2
        self.t_dense = np.linspace(0.0, 1.0, _DENSE)
        self._basis: dict[int, NDArray] = {}  # degree -> Bernstein matrix at t_dense
        self.reasons: list[str] = []

    def dense(self, control: NDArray) -> NDArray:
        """``(K, D, 2)`` curve points at ``t_dense`` (the Bernstein matrix cached per degree)."""
        deg = control.shape[-2] - 1
        basis = self._basis.get(deg)
        if basis is None:
            basis = self._basis[deg] = bernstein(deg, self.t_dense)
        return basis @ control

    def along_dense(self, q_dense: NDArray, t: NDArray) -> NDArray:
        """``(M, 2)``: ``q_dense (D, 2)`` linearly interpolated at ``t (M,)`` in [0, 1]."""
        x = t * (_DENSE - 1)
        i = np.minimum(x.astype(int), _DENSE - 2)
        f = (x - i)[:, None]
        return q_dense[i] * (1.0 - f) + q_dense[i + 1] * f

    # --- workspace curves -------------------------------------------------------------------

    def ik(self, pts: NDArray, elbow: str) -> tuple[NDArray, NDArray]:
        """IK ``(..., 2)`` on ``elbow`` and a mask of the points inside the reachable annulus.

        The closed form of :meth:`PlanarArm.ik` (q1 in (-pi, pi]), inlined without its input
        checks and with cos q2 clipped, so points outside the annulus map to its boundary and are
        flagged instead of raising. With ``s2 = +-sqrt(1 - c2^2)`` (the elbow's sign),
        ``q2 = atan2(s2, c2)`` and ``q1 = arg((x + i y) conj(l1 + l2 c2 + i l2 s2))``: the angle of
        the point minus that of the elbow-to-tip offset, wrapped by ``arg`` itself.
        """
        x, y = pts[..., 0], pts[..., 1]
        r2 = x * x + y * y
        tol = 1e-9 * self.r_out
        ok = (r2 >= (max(self.r_in - tol, 0.0)) ** 2) & (r2 <= (self.r_out + tol) ** 2)
        c2 = np.clip((r2 - self.l1 * self.l1 - self.l2 * self.l2) / (2 * self.l1 * self.l2), -1, 1)
        s2 = np.sqrt(1.0 - c2 * c2)
        if elbow == "down":
            s2 = -s2
        q2 = np.arctan2(s2, c2)
        q1 = np.angle((x + 1j * y) * ((self.l1 + self.l2 * c2) - 1j * (self.l2 * s2)))
        return np.stack((q1, q2), axis=-1), ok

    def workspace_dense(self, control: NDArray, elbow: str) -> tuple[NDArray, NDArray]:
        """Dense unwrapped configurations ``(K, D, 2)`` and reachability ``(K,)``."""
        q, ok = self.ik(self.dense(control), elbow)
        jump = np.diff(q, axis=-2)  # unwrapped: consecutive samples less than pi apart
        jump -= TWO_PI * np.round(jump / TWO_PI)
        q[:, 1:] = q[:, :1] + np.cumsum(jump, axis=-2)
        q += TWO_PI * np.round((self.start - q[:, :1, :]) / TWO_PI)
        return q, np.all(ok, axis=-1, keepdims=False).reshape(-1)

    def workspace_rows_fn(
        self, control: NDArray, elbow: str, q_dense: NDArray
    ) -> Callable[[NDArray], tuple[NDArray, NDArray]]:
        degree = len(control) - 1

        def rows(t: NDArray) -> tuple[NDArray, NDArray]:
            q, ok = self.ik(bernstein(degree, t) @ control, elbow)
            ref = self.along_dense(q_dense, t)
            return q + TWO_PI * np.round((ref - q) / TWO_PI), ok

        return rows

    # --- sampling and certification ---------------------------------------------------------

    def sample(
        self, rows_fn: Callable[[NDArray], tuple[NDArray, NDArray]], q_dense: NDArray
    ) -> tuple[NDArray, NDArray] | None:
        """Rows ``(N, 2)`` on the curve with every joint step <= resolution, and their t."""
        step = np.abs(np.diff(q_dense, axis=0)).max(axis=1)
        s = np.concatenate(([0.0], np.cumsum(step)))
        n_seg = max(1, int(np.ceil(s[-1] / (0.9 * self.res))))
        t = np.interp(np.linspace(0.0, s[-1], n_seg + 1), s, self.t_dense)
        t[0], t[-1] = 0.0, 1.0
        q, ok = rows_fn(t)
        for _ in range(_MAX_BISECT):
            if not ok.all():
                return None
            bad = np.abs(np.diff(q, axis=0)).max(axis=1) > self.res
            if not bad.any():
                break
            tm = 0.5 * (t[:-1][bad] + t[1:][bad])
            qm, okm = rows_fn(tm)
            order = np.argsort(np.concatenate((t, tm)), kind="stable")
            t = np.concatenate((t, tm))[order]
            q = np.concatenate((q, qm))[order]
            ok = np.concatenate((ok, okm))[order]
        else:
            return None
        q[0] = self.start
        q[-1] = self.goal + TWO_PI * np.round((q[-1] - self.goal) / TWO_PI)
        if np.abs(np.diff(q, axis=0)).max(initial=0.0) > self.res:
            return None
        return t, q

    def certify(
        self, rows_fn: Callable[[NDArray], tuple[NDArray, NDArray]], t: NDArray, q: NDArray
    ) -> tuple[NDArray, NDArray] | None:
        """Certified rows, bisecting on the curve the segments certify_path rejects."""
        for _ in range(_MAX_REFINE + 1):
            cert = certify_path(self.arm, self.scene, q, margin=self.margin)
            if cert.ok:
                return t, q
            j = cert.bad_segment
            if np.min(cert.clearance[j : j + 2]) <= self.margin:
                return None
            tm = np.array([0.5 * (t[j] + t[j + 1])])
            qm, okm = rows_fn(tm)
            if not okm.all():
                return None
            t = np.insert(t, j + 1, tm)
            q = np.insert(q, j + 1, qm, axis=0)
        self.reasons.append("a curve free when densely sampled could not be certified")
        return None

    def try_candidates(
        self,
        control: NDArray,
        meta: Sequence[tuple[tuple[int, ...], NDArray]],
        space: str,
        elbow: str,
        stage: str,
    ) -> BezierPlan | None:
        """Check a batch of control polygons ``(K, m+2, 2)``; the first certified one wins."""
        if space == "workspace":
            q_dense, reach = self.workspace_dense(control, elbow)
        else:
            q_dense = self.dense(control)
            reach = np.ones(len(control), bool)
        # Coarse to fine: every 4th sample first, all samples only for the survivors.
        clear = np.full(q_dense.shape[:2], np.inf)
        clear[:, ::4] = self.obs.clearance(q_dense[:, ::4], exact_below=self.exact_below)
        fine = reach & (clear.min(axis=-1) > self.margin)
        if fine.any():
            clear[fine] = self.obs.clearance(q_dense[fine], exact_below=self.exact_below)
        free = reach & (clear.min(axis=-1, initial=np.inf) > self.margin)
        self.last = (control, q_dense, reach, clear)
        if not reach.any():
            self.reasons.append(f"{stage}: every curve leaves the reachable annulus")
        elif not free.any():
            self.reasons.append(f"{stage}: every reachable curve collides")
        # The most clearance first (ties, e.g. when an end point is the closest, keep the
        # candidate order: least deformation first).
        score = np.round(clear.min(axis=-1, initial=np.inf), 9)
        for c in sorted(np.flatnonzero(free), key=lambda j: (-score[j], j)):
            if space == "workspace":
                rows_fn = self.workspace_rows_fn(control[c], elbow, q_dense[c])
            else:
                ctrl = control[c]

                def rows_fn(t: NDArray, ctrl: NDArray = ctrl) -> tuple[NDArray, NDArray]:
                    return bernstein(len(ctrl) - 1, t) @ ctrl, np.ones(len(t), bool)

            sampled = self.sample(rows_fn, q_dense[c])
            if sampled is None:
                continue
            done = self.certify(rows_fn, *sampled)
            if done is not None:
                idx, k = meta[int(c)]
                return BezierPlan(Trajectory(done[1]), space, control[c], done[0], idx, k, stage)
        return None


def _batches(items: list, size: int = _BATCH) -> Iterator[list]:
    for i in range(0, len(items), size):
        yield items[i : i + size]


class BezierPlanner:
    """The paper's Bezier-curve planner (see the module docstring for the method).

    Args:
        arm: a 2-link :class:`~elastic.arm.PlanarArm` (closed-form IK).
        resolution_deg: the largest change of any joint between consecutive rows (degrees, in
            (0, 180)).
        variant: "paper" (the method as published, k found by search) or "improved" (a superset
            that succeeds more often; the default).
        margin: clearance every point of the path must keep (length units, >= 0).
    """

    def __init__(
        self,
        arm: PlanarArm,
        resolution_deg: float = 5.0,
        variant: str = "improved",
        margin: float = 0.0,
    ) -> None:
        if not isinstance(arm, PlanarArm) or arm.n != 2:
            raise InputError(f"BezierPlanner needs a 2-link PlanarArm, got {arm!r}")
        if variant not in VARIANTS:
            raise UnknownOptionError("variant", variant, VARIANTS)
        res = positive(resolution_deg, "resolution_deg")
        if res >= 180.0:
            raise InputError(f"resolution_deg must be in (0, 180), got {resolution_deg!r}")
        self.arm = arm
        self.resolution_deg = res
        self.resolution = float(np.radians(res))
        self.variant = variant
        self.margin = positive(margin, "margin", allow_zero=True)

    def __repr__(self) -> str:
        return (
            f"BezierPlanner({self.arm!r}, resolution_deg={self.resolution_deg}, "
            f"variant={self.variant!r}, margin={self.margin})"
        )

    def plan(self, start: ArrayLike, goal: ArrayLike, scene: Scene) -> Trajectory:
        """A certified collision-free trajectory from ``start`` to ``goal`` (``(2,)``, rad).

        Raises:
            InputError: a configuration that is not a finite ``(2,)`` array, or not a Scene.
            InCollisionError: start or goal closer than ``margin`` to an obstacle.
            PlanningError: no candidate curve gave a certified trajectory (the reason says why).
        """
        return self.plan_detailed(start, goal, scene).trajectory

    def plan_detailed(self, start: ArrayLike, goal: ArrayLike, scene: Scene) -> BezierPlan:
        """As :meth:`plan`, returning the curve and the candidate that produced it."""
        q0 = as_config(start, 2, "start")
        q1 = as_config(goal, 2, "goal")
        if not isinstance(scene, Scene):
            raise InputError(f"scene must be a Scene, got {type(scene).__name__}")
        ctx = _Context(self, q0, q1, scene)
        clear = ctx.obs.clearance(np.stack((q0, q1)), exact_below=ctx.exact_below)
        for name, q, c in (("start", q0, clear[0]), ("goal", q1, clear[1])):
            if not c > self.margin:  # NaN counts as collision
                raise InCollisionError(
                    f"{name} {q.tolist()} has clearance {c:.6g} <= margin {self.margin}"
                )
        if np.all(np.abs(wrap_angle(q1 - q0)) < 1e-12):
            last = q1 + TWO_PI * np.round((q0 - q1) / TWO_PI)
            traj = Trajectory(last[None] if np.allclose(last, q0, atol=0) else q0[None])
            return BezierPlan(traj, "joint", np.stack((q0, q0)), np.zeros(1), (), np.zeros(0), "")
        plan = self._workspace(ctx)
        if plan is None and self.variant == "improved":
            plan = self._joint(ctx)
        if plan is None:
            reasons = "; ".join(dict.fromkeys(ctx.reasons)) or "no candidate curve was found"
            raise PlanningError(f"Bezier planner ({self.variant}) failed: {reasons}")
        return plan

    # --- candidate families -----------------------------------------------------------------

    def _workspace(self, ctx: _Context) -> BezierPlan | None:
        arm, q0, q1 = self.arm, ctx.start, ctx.goal
        elbow = arm.elbow_of(q1)
        a, b = arm.end_effector(np.stack((q0, q1)))
        q_a, _ = ctx.ik(a, elbow)
        if np.abs(wrap_angle(q_a - q0)).max() > 1e-6:
            ctx.reasons.append(
                f"start is not on the goal's elbow branch ({elbow!r}); "
                "a workspace curve cannot join them"
            )
            return None
        try:
            u, v = frame(a, b)
        except InputError:
            ctx.reasons.append("start and goal end effectors coincide")
            return None
        lr = arm.link_radius + self.margin

        # The paper: at most four obstacles, one shared k along u + v.
        depth = _straight_depth(ctx.obs, ctx.scene, q0, q1, self.margin)
        kept = _reduce(ctx.scene, depth, u, MAX_PAPER_OBSTACLES, self.margin)
        anchors = [_anchor(ctx.scene, i) for i in kept]
        scale = max((r for _, r in anchors), default=0.0) + lr
        gains = GAINS if kept else (0.0,)
        dirs = np.array([[1.0, 1.0]] * len(kept)).reshape(-1, 2)
        ks = [np.full(len(kept), g * scale) for g in gains]
        plan = self._try_workspace(ctx, kept, a, b, u, v, dirs, ks, elbow, "paper")
        if plan is not None or self.variant == "paper":
            return plan

        # Improved: all colliding obstacles, those the chord hits, the inner disc if crossed.
        chord = np.linspace(0.0, 1.0, _DENSE)[:, None] * (b - a) + a
        q_chord, reach = ctx.ik(chord, elbow)
        everything = set(_reduce(ctx.scene, depth, u, None, self.margin))
        if ctx.obs.m:
            hit = (
                ctx.obs.per_obstacle(q_chord, exact_below=ctx.exact_below).min(axis=0)
                <= self.margin
            )
            everything |= {int(i) for i in np.flatnonzero(hit)}
        base = [-1] if not reach.all() else []
        for stage in ("all-obstacles", "added-obstacles"):
            idx = _order_along(ctx.scene, tuple(sorted(everything)), u) + tuple(base)
            if not idx:
                return None
            plan = self._improved_family(ctx, idx, a, b, u, v, elbow, stage)
            if plan is not None:
                return plan
            new = self._hit_by_best(ctx) - everything
            if not new:
                return None
            everything |= new
        return None

    def _hit_by_best(self, ctx: _Context) -> set[int]:
        """Obstacles hit by the least-colliding reachable curve of the last batch."""
        _, q_dense, reach, clear = ctx.last
        if not reach.any() or ctx.obs.m == 0:
            return set()
        best = int(np.argmax(np.where(reach, clear.min(axis=-1), -np.inf)))
        per = ctx.obs.per_obstacle(q_dense[best], exact_below=ctx.exact_below).min(axis=0)
        return {int(i) for i in np.flatnonzero(per <= self.margin)}

    def _improved_family(
        self,
        ctx: _Context,
        idx: tuple[int, ...],
        a: NDArray,
        b: NDArray,
        u: NDArray,
        v: NDArray,
        elbow: str,
        stage: str,
    ) -> BezierPlan | None:
        lr = self.arm.link_radius + self.margin
        anchors = [_anchor(ctx.scene, i, ctx.r_in) for i in idx]
        scale = np.array([r for _, r in anchors]) + lr
        side = np.array([-np.sign(float((c - a) @ v)) or 1.0 for c, _ in anchors])
        m = len(idx)
        patterns = [
            np.tile(d, (m, 1)) for d in ((1, 1), (1, -1), (0, 1), (0, -1), (-1, 1), (-1, -1))
        ]
        patterns += [np.stack((np.full(m, su), side), axis=1) for su in (1.0, 0.0)]
        cands = [(d, g * scale) for g in GAINS for d in patterns]
        for batch in _batches(cands):
            plan = self._try_workspace(ctx, idx, a, b, u, v, None, None, elbow, stage, batch=batch)
            if plan is not None:
                return plan
        return None

    def _try_workspace(
        self,
        ctx: _Context,
        idx: tuple[int, ...],
        a: NDArray,
        b: NDArray,
        u: NDArray,
        v: NDArray,
        dirs: NDArray | None,
        ks: list[NDArray] | None,
        elbow: str,
        stage: str,
        batch: list[tuple[NDArray, NDArray]] | None = None,
    ) -> BezierPlan | None:
        """Control polygons ``A, c_i + k_i (alpha_i u + beta_i v), B`` for (dirs, k) pairs."""
        if batch is None:
            assert dirs is not None and ks is not None
            batch = [(dirs, k) for k in ks]
        centers = np.array([_anchor(ctx.scene, i, ctx.r_in)[0] for i in idx]).reshape(-1, 2)
        d = np.array([dd for dd, _ in batch]).reshape(len(batch), len(idx), 2)
        k = np.array([kk for _, kk in batch]).reshape(len(batch), len(idx))
        offsets = k[..., None] * (d[..., :1] * u + d[..., 1:] * v)  # (K, m, 2)
        inner = centers + offsets
        ends = np.broadcast_to(np.stack((a, b)), (len(batch), 2, 2))
        control = np.concatenate((ends[:, :1], inner, ends[:, 1:]), axis=1)
        meta = [(idx, k[j]) for j in range(len(batch))]
        return ctx.try_candidates(control, meta, "workspace", elbow, stage)

    def _joint(self, ctx: _Context) -> BezierPlan | None:
        """Cubic joint-space curves to the four nearest 2 pi images of the goal, bent sideways."""
        q0 = ctx.start
        base = q0 + wrap_angle(ctx.goal - q0)
        shifts = TWO_PI * np.array([(i, j) for i in (-1, 0, 1) for j in (-1, 0, 1)], float)
        ends = base + shifts
        ends = ends[np.argsort(np.linalg.norm(ends - q0, axis=1), kind="stable")[:4]]
        cands = []
        for level in _JOINT_LEVELS:
            pairs = {
                (x, y)
                for x in (-level, 0.0, level)
                for y in (-level, 0.0, level)
                if max(abs(x), abs(y)) == level
            }
            for e in ends:
                dq = e - q0
                w = np.array([-dq[1], dq[0]]) / np.linalg.norm(dq)
                for x, y in sorted(pairs):
                    ctrl = np.stack((q0, q0 + dq / 3 + x * w, q0 + 2 * dq / 3 + y * w, e))
                    cands.append((ctrl, np.array([x, y])))
        for batch in _batches(cands):
            control = np.array([c for c, _ in batch])
            meta = [((), kk) for _, kk in batch]
            plan = ctx.try_candidates(control, meta, "joint", "", "joint")
            if plan is not None:
                return plan
        return None
