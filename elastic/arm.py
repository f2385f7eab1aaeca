"""Kinematics of an n-link planar arm with revolute joints and its base at the origin.

Joint i's angle is relative to link i-1 (the paper's convention), so the absolute angle of link i
is ``theta_i = q_0 + ... + q_i`` and joint positions are

    o_0 = 0,   o_{i+1} = o_i + l_i (cos theta_i, sin theta_i).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from elastic._validate import as_float_array, positive
from elastic.errors import InputError, UnknownOptionError, UnreachableError

Elbow = Literal["up", "down"]
ELBOWS: tuple[str, ...] = ("up", "down")


class PlanarArm:
    """An n-link planar arm; links are capsules of radius ``link_radius`` around their centrelines.

    Args:
        lengths: link lengths, base first (length units). The paper's arm is ``(10.0, 7.0)``.
        link_radius: half-width of every link (length units, >= 0); 0 makes links segments.
    """

    def __init__(self, lengths: Sequence[float] = (10.0, 7.0), link_radius: float = 0.0) -> None:
        lengths_arr = as_float_array(lengths, "lengths", (None,))
        if lengths_arr.size == 0 or np.any(lengths_arr <= 0):
            raise InputError(f"lengths must be a non-empty sequence of positive numbers: {lengths}")
        self._lengths = lengths_arr
        self._lengths.setflags(write=False)
        self.link_radius = positive(link_radius, "link_radius", allow_zero=True)
        # reach[k] = l_k + ... + l_{n-1}: how far any arm point moves per radian of joint k.
        self._reach = np.cumsum(lengths_arr[::-1])[::-1].copy()
        self._reach.setflags(write=False)

    @property
    def lengths(self) -> NDArray:
        """Link lengths ``(n,)``."""
        return self._lengths

    @property
    def n(self) -> int:
        """Number of joints (= links)."""
        return int(self._lengths.size)

    @property
    def reach(self) -> NDArray:
        """``(n,)``: R_k = sum of the lengths of links k..n-1, the lever arm of joint k.

        No point of the arm moves more than ``sum_k R_k |dq_k|`` when the joints change by ``dq``
        (along the straight joint-space segment), the bound behind the elastic tunnel.
        """
        return self._reach

    def __repr__(self) -> str:
        return f"PlanarArm(lengths={tuple(self._lengths.tolist())}, link_radius={self.link_radius})"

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
        out = np.zeros((*q_arr.shape[:-1], self.n + 1, 2))
        np.cumsum(steps, axis=-2, out=out[..., 1:, :])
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
        ax = np.zeros_like(bx)
        ay = np.zeros_like(by)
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
        q1 = atan2(y, x) - atan2(l2 sin q2, l1 + l2 cos q2). q1 is returned in (-pi, pi].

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
        return np.stack((q1, q2), axis=-1)

    @staticmethod
    def elbow_of(q: ArrayLike) -> Elbow:
        """The elbow branch of a 2-link configuration: "up" when q2 mod 2 pi is in [0, pi]."""
        q2 = float(np.mod(np.asarray(q, dtype=float)[..., 1], 2 * np.pi))
        return "up" if q2 <= np.pi else "down"
