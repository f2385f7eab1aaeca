"""Witness pairs of the arm's links and the obstacles, and the repulsion torques they exert.

The strip's repulsion (Brock & Khatib 2002, eq. 2, with Khatib's 1986 linear law) acts at the
witness point ``p`` of each link-obstacle pair within the influence distance ``d0``:
``F = k_r (d0 - d) n`` in the workspace, and on the joints ``Gamma_k = sum_{links i >= k} sum_m
(p - o_k) x F``, the transpose of the point Jacobian applied to ``F``. The fused compiled pass of
:mod:`elastic.geometry.clearance_witness_kernels` computes the same sums without keeping the
witnesses; :func:`external_torques_witnesses` is its numpy reference.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

__all__ = ["LinkWitnesses", "external_torques_witnesses", "joint_torques"]


class LinkWitnesses(NamedTuple):
    """Link-to-obstacle distances with witnesses, points as complex numbers ``x + iy``.

    The strip's force inputs: the fields of :class:`elastic.geometry.scene.LinkDistances` that the
    forces
    need, plus the joint positions of the point Jacobians. Shapes for configurations ``(..., n)``
    and M obstacles: ``(..., n, M)``, except ``origin`` ``(..., n)``.

    Attributes:
        distance: signed distance between link capsule and obstacle (link radius subtracted).
        point: witness point ``p`` on the link's centreline.
        normal: unit normal from the obstacle toward the link (for a circle ``(p - c) / |p - c|``,
            the link's left normal when the centre lies on the centreline, as
            :func:`elastic.geometry.primitives.segment_circle_xy`).
        origin: the link's start point ``o_k`` (joint k).
    """

    distance: NDArray
    point: NDArray
    normal: NDArray
    origin: NDArray


def external_torques_witnesses(w: LinkWitnesses, d0: float, k_r: float) -> NDArray | None:
    """``(N, n)``: :func:`external_torques` from complex witnesses; None when all are zero.

    The strip's linear law ``|F| = k_r max(d0 - d, 0)`` summed by :func:`joint_torques`. Returns
    ``None`` (no force anywhere) when no link is within ``d0`` of an obstacle.
    """
    d = w.distance
    if d.size == 0 or not np.minimum.reduce(d, axis=None) < d0:
        return None
    mag = np.maximum(d0 - d, 0.0)
    mag *= k_r
    return joint_torques(w, mag)


def joint_torques(w: LinkWitnesses, magnitude: NDArray) -> NDArray:
    """``(..., n)``: ``Gamma_k = sum_{links i >= k} sum_m (p_im - o_k) x F_im`` with the forces
    ``F = magnitude n`` (``magnitude`` ``(..., n, M)``, 0 where a pair exerts none), i.e.
    ``sum J_p^T F`` over the witness points: the suffix sums ``Gamma_k = T_k - o_k x P_k`` of the
    torques ``T = sum p x F`` and forces ``P = sum F``, with the 2-D cross product
    ``a x b = Im(conj(a) b)``."""
    f = magnitude * w.normal  # (..., n, M) workspace forces
    torque = np.add.reduce((w.point.conj() * f).imag, axis=-1)  # (..., n): sum_m p x F
    force = np.add.reduce(f, axis=-1)
    if torque.shape[-1] > 1:  # suffix sums over links i >= k
        torque = np.flip(np.add.accumulate(np.flip(torque, -1), axis=-1), -1)
        force = np.flip(np.add.accumulate(np.flip(force, -1), axis=-1), -1)
    return torque - (w.origin.conj() * force).imag
