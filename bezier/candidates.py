"""One plan's candidate curves: IK, dense pre-check, sampling at the resolution, certificate.

A :class:`PlanContext` holds what one ``BezierPlanner.plan`` call shares between its candidate
families; :meth:`PlanContext.try_candidates` checks a batch of control polygons and returns the
first certified :class:`BezierPlan`. The sampling and verification rules are those of the module
docstring of :mod:`bezier.planner`.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from bezier import plan_compiled
from bezier.curve import bernstein
from bezier.ik_types import limits_of, within
from elastic.geometry.angles import TWO_PI
from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Scene
from elastic.planners.certify import certify_path
from elastic.planners.trajectory import Trajectory

DENSE = 129  # curve parameters per candidate for the reachability / collision pre-check
_MAX_BISECT = 40  # rounds of halving over-long row intervals
_MAX_REFINE = 8  # rounds of bisecting a segment certify_path rejects
BATCH = 48  # candidates evaluated together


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


class PlanContext:
    """Everything one ``plan`` call shares between its candidate families."""

    def __init__(
        self,
        arm: PlanarArm,
        resolution: float,
        margin: float,
        start: NDArray,
        goal: NDArray,
        scene: Scene,
    ) -> None:
        self.arm = arm
        self.res = resolution  # rad, the largest joint step between rows
        self.margin = margin
        self.start, self.goal, self.scene = start, goal, scene
        self.obs = scene.kernel(self.arm)
        self.exact_below = self.margin + 1.0
        lengths = self.arm.lengths
        # The reachable annulus of the end effector about the base (any n, no joint limits).
        self.r_out = float(lengths.sum())
        self.r_in = max(0.0, 2.0 * float(lengths.max()) - self.r_out)
        self.base = np.asarray(getattr(self.arm, "base", np.zeros(2)), dtype=float)
        self.limits = limits_of(self.arm)
        self.t_dense = np.linspace(0.0, 1.0, DENSE)
        self._basis: dict[int, NDArray] = {}  # degree -> Bernstein matrix at t_dense
        self.reasons: list[str] = []
        self.hits: set[int] = set()  # obstacles tracked curves collided with (n != 2)
        self.compiled = plan_compiled.eligible(arm, self.obs)
        if self.compiled:
            self.geo = plan_compiled.geometry(
                arm, self.r_in, self.r_out, resolution, margin, self.exact_below
            )

    def dense(self, control: NDArray) -> NDArray:
        """``(K, D, 2)`` curve points at ``t_dense`` (the Bernstein matrix cached per degree)."""
        deg = control.shape[-2] - 1
        basis = self._basis.get(deg)
        if basis is None:
            basis = self._basis[deg] = bernstein(deg, self.t_dense)
        return basis @ control

    def along_dense(self, q_dense: NDArray, t: NDArray) -> NDArray:
        """``(M, 2)``: ``q_dense (D, 2)`` linearly interpolated at ``t (M,)`` in [0, 1]."""
        x = t * (DENSE - 1)
        i = np.minimum(x.astype(int), DENSE - 2)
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
        l1, l2 = (float(x) for x in self.arm.lengths)
        x, y = pts[..., 0] - self.base[0], pts[..., 1] - self.base[1]
        r2 = x * x + y * y
        tol = 1e-9 * self.r_out
        ok = (r2 >= (max(self.r_in - tol, 0.0)) ** 2) & (r2 <= (self.r_out + tol) ** 2)
        c2 = np.clip((r2 - l1 * l1 - l2 * l2) / (2 * l1 * l2), -1, 1)
        s2 = np.sqrt(1.0 - c2 * c2)
        if elbow == "down":
            s2 = -s2
        q2 = np.arctan2(s2, c2)
        q1 = np.angle((x + 1j * y) * ((l1 + l2 * c2) - 1j * (l2 * s2)))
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
        if np.any(np.round((q[-1] - self.goal) / TWO_PI) != 0):
            return None  # try_candidates filtered these; the rows' last point confirms
        q[0], q[-1] = self.start, self.goal
        if np.abs(np.diff(q, axis=0)).max(initial=0.0) > self.res:
            return None
        if self.limits.limited.any() and not np.all(within(self.limits, q)):
            return None
        return t, q

    def certify(
        self, rows_fn: Callable[[NDArray], tuple[NDArray, NDArray]], t: NDArray, q: NDArray
    ) -> tuple[NDArray, NDArray] | None:
        """Certified rows, bisecting on the curve the segments certify_path rejects."""
        for _ in range(_MAX_REFINE + 1):
            cert = certify_path(self.arm, self.scene, q, margin=self.margin)
            if cert.ok:
                if self.limits.limited.any() and not np.all(within(self.limits, q)):
                    return None
                return t, q
            j = cert.bad_segment
            if not np.min(cert.clearance[j : j + 2]) > self.margin:  # NaN counts as collision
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
        if self.compiled:
            return self._try_compiled(control, meta, space, elbow, stage)
        if space == "workspace":
            q_dense, reach = self.workspace_dense(control, elbow)
        else:
            q_dense = self.dense(control)
            reach = np.ones(len(control), bool)
        if self.limits.limited.any():  # a configuration beyond a joint limit is unreachable
            reach &= np.all(within(self.limits, q_dense), axis=-1)
        # Coarse to fine: every 4th sample first, all samples only for the survivors; curves
        # already out of reach are not measured (their clearance stays inf, unused).
        clear = np.full(q_dense.shape[:2], np.inf)
        if reach.any():
            clear[reach, ::4] = self.obs.clearance(
                q_dense[reach, ::4], exact_below=self.exact_below
            )
        fine = reach & (clear.min(axis=-1) > self.margin)
        if fine.any():
            clear[fine] = self.obs.clearance(q_dense[fine], exact_below=self.exact_below)
        free = reach & (clear.min(axis=-1, initial=np.inf) > self.margin)
        self.last = (control, q_dense, reach, clear)
        # The continuous continuation must end at the goal as given, not whole turns from it.
        at_goal = np.all(np.round((q_dense[:, -1] - self.goal) / TWO_PI) == 0, axis=-1)
        if not reach.any():
            self.reasons.append(f"{stage}: every curve leaves the reachable annulus")
        elif not (reach & at_goal).any():
            self.reasons.append(f"{stage}: every reachable curve ends a whole turn from the goal")
        elif not free.any():
            self.reasons.append(f"{stage}: every reachable curve collides")
        free &= at_goal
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

    def _try_compiled(
        self,
        control: NDArray,
        meta: Sequence[tuple[tuple[int, ...], NDArray]],
        space: str,
        elbow: str,
        stage: str,
    ) -> BezierPlan | None:
        """:meth:`try_candidates` by :func:`bezier.plan_compiled.try_batch`: the same reasons,
        ``last`` and winner (to rounding)."""
        self.dense(control[:1])  # the Bernstein matrix of this degree, cached
        basis = self._basis[control.shape[-2] - 1]
        got = plan_compiled.try_batch(
            self.obs, control, basis, self.t_dense, space == "workspace", self.geo, elbow,
            self.start, self.goal,
        )  # fmt: skip
        self.last = (control, got.q_dense, got.reach, got.clear)
        why = (
            "",
            f"{stage}: every curve leaves the reachable annulus",
            f"{stage}: every reachable curve ends a whole turn from the goal",
            f"{stage}: every reachable curve collides",
        )[got.why]
        if why:
            self.reasons.append(why)
        if got.refused:
            self.reasons.append("a curve free when densely sampled could not be certified")
        if got.winner < 0:
            return None
        idx, k = meta[got.winner]
        traj = Trajectory(got.q)
        return BezierPlan(traj, space, control[got.winner], got.t, idx, k, stage)


def batches(items: list, size: int = BATCH) -> Iterator[list]:
    """``items`` in consecutive lists of at most ``size``."""
    for i in range(0, len(items), size):
        yield items[i : i + size]
