"""Kinematics of an n-link planar arm with revolute joints: links, radii, joint limits, base.

Joint i's angle is relative to link i-1 (the paper's convention), so the absolute angle of link i
is ``theta_i = q_0 + ... + q_i`` and joint positions are

    o_0 = base,   o_{i+1} = o_i + l_i (cos theta_i, sin theta_i).

Link i is the capsule of radius ``r_i`` around the segment ``o_i -> o_{i+1}``. A limited joint k
lives in the interval ``[lower_k, upper_k]`` and never wraps (its values are real numbers, and a
motion between two values inside the interval stays inside it, the interval being convex); an
unlimited joint is a circle, as in the paper. The named arms (:data:`~elastic.geometry.arm.PRESETS`)
are in :mod:`elastic.geometry.arm`, the arguments' checks in :mod:`elastic.geometry.arm_checks`.

Optional rate limits bound each joint's acceleration ``|q''_k| <= A_k`` (rad/s^2) and jerk
``|q'''_k| <= J_k`` (rad/s^3); the velocity limit is the controller's
(:attr:`elastic.params.ReplannerParams.max_joint_speed`). The arm only carries them: the world
(:class:`sim.world.World`) enforces them and the command filter
(:mod:`elastic.control.command_filter`) respects them.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from elastic.errors import InputError, UnknownOptionError, UnreachableError
from elastic.geometry.arm_checks import frozen, limits_of, radii_of, rate_limits_of
from elastic.validate import as_float_array

Elbow = Literal["up", "down"]
ELBOWS: tuple[str, ...] = ("up", "down")


class PlanarArm:
    """An n-link planar arm of capsule links, with optional joint limits and self-collision.

    Args:
        lengths: link lengths, base first (length units). The paper's arm is ``(10.0, 7.0)``.
        link_radius: half-width of the links (length units, >= 0): one value for every link or
            one per link; 0 makes a link a segment.
        joint_limits: None (no limits) or one entry per joint: ``(lo, hi)`` in radians, finite,
            ``lo < hi`` (both ends allowed), or None for an unlimited joint.
        base: ``(2,)`` world position of joint 0 (length units).
        self_collision: check non-adjacent link capsules against each other (the self-distance,
            :mod:`elastic.geometry.self_collision`, is one more term of every clearance).
        max_joint_accel: None (no limit) or the largest ``|q''_k|`` (rad/s^2), finite and > 0:
            one value for every joint or one per joint.
        max_joint_jerk: None (no limit) or the largest ``|q'''_k|`` (rad/s^3), likewise.

    Raises:
        InputError: any argument malformed, non-finite or out of range.
    """

    def __init__(
        self,
        lengths: Sequence[float] = (10.0, 7.0),
        link_radius: float | Sequence[float] = 0.0,
        joint_limits: Sequence[tuple[float, float] | None] | None = None,
        base: Sequence[float] = (0.0, 0.0),
        self_collision: bool = False,
        max_joint_accel: float | Sequence[float] | None = None,
        max_joint_jerk: float | Sequence[float] | None = None,
    ) -> None:
        lengths_arr = as_float_array(lengths, "lengths", (None,))
        if lengths_arr.size == 0 or np.any(lengths_arr <= 0):
            raise InputError(f"lengths must be a non-empty sequence of positive numbers: {lengths}")
        n = int(lengths_arr.size)
        self._lengths = frozen(lengths_arr.copy())
        self._radii = frozen(radii_of(link_radius, n))
        lower, upper = limits_of(joint_limits, n)
        self._lower, self._upper = frozen(lower), frozen(upper)
        self._limited = frozen(np.isfinite(lower))
        self._has_limits = bool(self._limited.any())
        self._base = frozen(as_float_array(base, "base", (2,)).copy())
        if not isinstance(self_collision, (bool, np.bool_)):
            raise InputError(f"self_collision must be True or False, got {self_collision!r}")
        self._self_collision = bool(self_collision)
        self._max_accel = rate_limits_of(max_joint_accel, n, "max_joint_accel")
        self._max_jerk = rate_limits_of(max_joint_jerk, n, "max_joint_jerk")
        # reach[k] = l_k + ... + l_{n-1}: how far any arm point moves per radian of joint k.
        self._reach = frozen(np.cumsum(lengths_arr[::-1])[::-1].copy())
        pairs = [(i, j) for i in range(n) for j in range(i + 2, n)] if self._self_collision else []
        self._pairs = frozen(np.array(pairs, dtype=np.int64).reshape(-1, 2))

    @property
    def lengths(self) -> NDArray:
        """Link lengths ``(n,)``."""
        return self._lengths

    @property
    def n(self) -> int:
        """Number of joints (= links)."""
        return int(self._lengths.size)

    @property
    def link_radii(self) -> NDArray:
        """``(n,)`` read-only: each link's half-width (length units)."""
        return self._radii

    @property
    def link_radius(self) -> float:
        """The thickest link's half-width: a conservative single value for code that treats every
        link alike (it overestimates the thinner links, so a clearance computed with it is a lower
        bound). Equal to every radius when the links are alike, as the paper's."""
        return float(self._radii.max())

    @property
    def uniform_radius(self) -> bool:
        """True when every link has the same radius."""
        return bool(np.all(self._radii == self._radii[0]))

    @property
    def base(self) -> NDArray:
        """``(2,)`` read-only: the world position of joint 0."""
        return self._base

    @property
    def lower(self) -> NDArray:
        """``(n,)`` read-only lower joint limits (rad), ``-inf`` for an unlimited joint."""
        return self._lower

    @property
    def upper(self) -> NDArray:
        """``(n,)`` read-only upper joint limits (rad), ``+inf`` for an unlimited joint."""
        return self._upper

    @property
    def limited(self) -> NDArray:
        """``(n,)`` read-only bool: which joints have limits (and so never wrap)."""
        return self._limited

    @property
    def has_limits(self) -> bool:
        """True when some joint is limited."""
        return self._has_limits

    @property
    def plain(self) -> bool:
        """True for an arm of the paper's model: no limits, one radius for every link, the base
        at the origin and no self-collision (what the 2-link grid search and its compiled kernels
        assume)."""
        return (
            not self._has_limits
            and self.uniform_radius
            and not self._base.any()
            and not self._self_collision
        )

    @property
    def joint_limits(self) -> tuple[tuple[float, float] | None, ...]:
        """The limits as given to the constructor: ``(lo, hi)`` or None per joint."""
        return tuple(
            (float(lo), float(hi)) if lim else None
            for lo, hi, lim in zip(self._lower, self._upper, self._limited, strict=True)
        )

    @property
    def self_collision(self) -> bool:
        """True when non-adjacent links are checked against each other."""
        return self._self_collision

    @property
    def self_pairs(self) -> NDArray:
        """``(P, 2)`` int: the link pairs ``(i, j)``, ``j >= i + 2``, checked for self-collision
        (empty without ``self_collision``, or for fewer than three links)."""
        return self._pairs

    @property
    def max_joint_accel(self) -> NDArray | None:
        """``(n,)`` read-only largest ``|q''_k|`` (rad/s^2), or None (no limit)."""
        return self._max_accel

    @property
    def max_joint_jerk(self) -> NDArray | None:
        """``(n,)`` read-only largest ``|q'''_k|`` (rad/s^3), or None (no limit)."""
        return self._max_jerk

    @property
    def rate_limited(self) -> bool:
        """True when the arm has an acceleration or a jerk limit."""
        return self._max_accel is not None or self._max_jerk is not None

    def within_limits(self, q: ArrayLike) -> NDArray:
        """``(...)`` bool: ``lower <= q <= upper`` in every joint of ``q (..., n)`` (NaN is
        outside)."""
        q_arr = self._check_q(q)
        return np.all((q_arr >= self._lower) & (q_arr <= self._upper), axis=-1)

    def clip(self, q: ArrayLike) -> NDArray:
        """``q (..., n)`` projected onto the limits' box (unlimited joints unchanged); a new
        array. The projection is the nearest point of the box in every norm (it acts per joint).
        """
        return np.clip(self._check_q(q), self._lower, self._upper)

    def check_within_limits(self, q: ArrayLike, name: str = "q") -> NDArray:
        """``q (n,)`` as a finite float array inside the limits.

        Raises:
            InputError: malformed, not finite, or outside the limits (the message names the
                joint).
        """
        q_arr = as_float_array(q, name, (self.n,))
        out = (q_arr < self._lower) | (q_arr > self._upper)
        if out.any():
            k = int(np.argmax(out))
            raise InputError(
                f"{name} joint {k} is {q_arr[k]:.6g} rad, outside its limits "
                f"[{self._lower[k]:.6g}, {self._upper[k]:.6g}]"
            )
        return q_arr

    @property
    def cache_key(self) -> tuple:
        """Everything that determines this arm, hashable: its geometry (arms with equal keys have
        equal clearances everywhere; kernels are cached by it) and its rate limits."""
        rates = tuple(None if r is None else r.tobytes() for r in (self._max_accel, self._max_jerk))
        return (
            self._lengths.tobytes(), self._radii.tobytes(), self._base.tobytes(),
            self._lower.tobytes(), self._upper.tobytes(), self._self_collision, rates,
        )  # fmt: skip

    @property
    def reach(self) -> NDArray:
        """``(n,)``: R_k = sum of the lengths of links k..n-1, the lever arm of joint k.

        No point of the arm moves more than ``sum_k R_k |dq_k|`` when the joints change by ``dq``
        (along the straight joint-space segment), the bound behind the elastic tunnel. The same
        bound holds for the motion of link j relative to link i (only joints ``i+1..j`` move it,
        with lever arms at most ``R_k``), so the self-distance obeys it too.
        """
        return self._reach

    def __repr__(self) -> str:
        parts = [f"lengths={tuple(self._lengths.tolist())}"]
        radius: Any = self.link_radius if self.uniform_radius else tuple(self._radii.tolist())
        parts.append(f"link_radius={radius}")
        if self.has_limits:
            parts.append(f"joint_limits={self.joint_limits}")
        if np.any(self._base != 0):
            parts.append(f"base={tuple(self._base.tolist())}")
        if self._self_collision:
            parts.append("self_collision=True")
        rates = (("max_joint_accel", self._max_accel), ("max_joint_jerk", self._max_jerk))
        for name, rate in rates:
            if rate is not None:
                value: Any = float(rate[0]) if np.all(rate == rate[0]) else tuple(rate.tolist())
                parts.append(f"{name}={value}")
        return f"PlanarArm({', '.join(parts)})"

    def _check_q(self, q: ArrayLike) -> NDArray:
        q_arr = np.asarray(q, dtype=float)
        if q_arr.ndim == 0 or q_arr.shape[-1] != self.n:
            raise InputError(f"configurations must have shape (..., {self.n}), got {q_arr.shape}")
        return q_arr

    def fk(self, q: ArrayLike) -> NDArray:
        """Joint positions ``(..., n+1, 2)`` (base first, end effector last) for ``q (..., n)``."""
        q_arr = self._check_q(q)
        theta = np.cumsum(q_arr, axis=-1)  # (..., n) absolute link angles
        steps = self._lengths[:, None] * np.stack((np.cos(theta), np.sin(theta)), axis=-1)
        out = np.empty((*q_arr.shape[:-1], self.n + 1, 2))
        out[..., 0, :] = self._base
        np.cumsum(steps, axis=-2, out=out[..., 1:, :])
        if np.any(self._base != 0):
            out[..., 1:, :] += self._base
        return out

    def end_effector(self, q: ArrayLike) -> NDArray:
        """End-effector position ``(..., 2)``."""
        return self.fk(q)[..., -1, :]

    def segment_xy(self, q: ArrayLike) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        """Link centrelines by coordinate: ``(ax, ay, bx, by)``, each ``(..., n)``.

        The component-wise form of :meth:`segments`, cheaper for the distance kernels.
        """
        q_arr = self._check_q(q)
        theta = np.add.accumulate(q_arr, axis=-1)
        bx = np.add.accumulate(self._lengths * np.cos(theta), axis=-1)
        by = np.add.accumulate(self._lengths * np.sin(theta), axis=-1)
        bx += self._base[0]
        by += self._base[1]
        ax = np.empty_like(bx)
        ay = np.empty_like(by)
        ax[..., 0], ay[..., 0] = self._base
        ax[..., 1:] = bx[..., :-1]
        ay[..., 1:] = by[..., :-1]
        return ax, ay, bx, by

    def segments(self, q: ArrayLike) -> tuple[NDArray, NDArray]:
        """Link centrelines as ``(a, b)``, each ``(..., n, 2)``: link i runs from a[i] to b[i]."""
        joints = self.fk(q)
        return joints[..., :-1, :], joints[..., 1:, :]

    def jacobian(self, q: ArrayLike, link: int | None = None, s: ArrayLike = 1.0) -> NDArray:
        """Jacobian ``(..., 2, n)`` of the point a fraction ``s`` along link ``link``.

        The point is ``p = o_link + s (o_{link+1} - o_link)``; ``link=None`` is the last link, so
        the default (``s=1``) is the end effector. Column k <= link is the planar cross product
        ``(-(p_y - o_k,y), p_x - o_k,x)``; columns k > link are zero (the point does not move with
        joints beyond its link).

        Args:
            q: configurations ``(..., n)``.
            link: link index in ``[0, n)``.
            s: fraction along the link, broadcastable to ``q.shape[:-1]``.
        """
        q_arr = self._check_q(q)
        i = self.n - 1 if link is None else int(link)
        if not 0 <= i < self.n:
            raise InputError(f"link must be in [0, {self.n}), got {link}")
        joints = self.fk(q_arr)
        s_arr = np.asarray(s, dtype=float)[..., None]
        p = joints[..., i, :] + s_arr * (joints[..., i + 1, :] - joints[..., i, :])  # (..., 2)
        return self.jacobian_at(q_arr, i, p, joints)

    def jacobian_at(
        self, q: ArrayLike, link: int | NDArray, p: ArrayLike, joints: NDArray | None = None
    ) -> NDArray:
        """Jacobian ``(..., 2, n)`` of the world point ``p (..., 2)`` rigidly attached to ``link``.

        ``link`` may be an integer array broadcastable to ``q.shape[:-1]``; ``joints`` is
        ``fk(q)`` when the caller already has it.
        """
        q_arr = self._check_q(q)
        if joints is None:
            joints = self.fk(q_arr)
        p_arr = np.asarray(p, dtype=float)
        r = p_arr[..., None, :] - joints[..., :-1, :]  # (..., n, 2): p - o_k
        cols = np.stack((-r[..., 1], r[..., 0]), axis=-2)  # (..., 2, n)
        k = np.arange(self.n)
        mask = k <= np.asarray(link)[..., None]  # (..., n)
        return cols * mask[..., None, :]

    def ik(self, xy: ArrayLike, elbow: Elbow = "up") -> NDArray:
        """Closed-form inverse kinematics of a 2-link arm: ``xy (..., 2)`` -> ``q (..., 2)``.

        With r^2 = x^2 + y^2, cos q2 = (r^2 - l1^2 - l2^2) / (2 l1 l2); ``elbow="up"`` takes
        q2 in [0, pi] (the paper's convention), ``"down"`` q2 in [-pi, 0]; then
        q1 = atan2(y, x) - atan2(l2 sin q2, l1 + l2 cos q2), with ``(x, y)`` relative to the base.
        q1 is returned in (-pi, pi], or for a limited joint 0 the turn of it inside the limits
        when one exists (the result is not checked against the limits: :meth:`within_limits`).

        Raises:
            UnreachableError: a point outside |l1 - l2| <= r <= l1 + l2 (beyond 1e-9 relative).
            UnknownOptionError: ``elbow`` not "up" or "down".
        """
        if self.n != 2:
            raise InputError(f"closed-form ik is for 2-link arms; this arm has {self.n} links")
        if elbow not in ELBOWS:
            raise UnknownOptionError("elbow", elbow, ELBOWS)
        p = as_float_array(xy, "xy")
        if p.ndim == 0 or p.shape[-1] != 2:
            raise InputError(f"xy must have shape (..., 2), got {p.shape}")
        p = p - self._base
        l1, l2 = self._lengths
        r2 = np.sum(p * p, axis=-1)
        c2 = (r2 - l1 * l1 - l2 * l2) / (2 * l1 * l2)
        tol = 1e-9 * max(1.0, (l1 + l2) ** 2 / (l1 * l2))
        if np.any(np.abs(c2) > 1 + tol):
            r = np.sqrt(r2)
            bad = r[np.abs(c2) > 1 + tol].ravel()[0]
            raise UnreachableError(
                f"point at distance {bad:.6g} from the base is unreachable: "
                f"reach is [{abs(l1 - l2):.6g}, {l1 + l2:.6g}]"
            )
        q2 = np.arccos(np.clip(c2, -1.0, 1.0))
        if elbow == "down":
            q2 = -q2
        q1 = np.arctan2(p[..., 1], p[..., 0]) - np.arctan2(l2 * np.sin(q2), l1 + l2 * np.cos(q2))
        q1 = np.mod(q1 + np.pi, 2 * np.pi) - np.pi
        if self._limited[0]:  # the turn of q1 inside its limits, where there is one
            lo, hi = self._lower[0], self._upper[0]
            shifted = q1 + 2 * np.pi * np.ceil((lo - q1) / (2 * np.pi))
            q1 = np.where((q1 >= lo) & (q1 <= hi), q1, np.where(shifted <= hi, shifted, q1))
        return np.stack((q1, q2), axis=-1)

    @staticmethod
    def elbow_of(q: ArrayLike) -> Elbow:
        """The elbow branch of a 2-link configuration: "up" when q2 mod 2 pi is in [0, pi]."""
        q2 = float(np.mod(np.asarray(q, dtype=float)[..., 1], 2 * np.pi))
        return "up" if q2 <= np.pi else "down"
