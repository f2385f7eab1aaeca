"""The force laws: the strip's repulsion, contraction and posture, and the evasion's repulsion.

Both repulsive laws live here; the strip uses the linear one, the replanner's evasion the other.

External (repulsive) force. Every (link, obstacle) pair within the influence distance ``d0``
contributes one control point: the witness point ``p`` on the link's centreline that is nearest to
the obstacle (``Scene.distances``). On it acts the linear repulsion of Brock & Khatib (2002):

    F = k_r (d0 - d) n   for d < d0,  else 0,

with ``d`` the signed capsule distance and ``n`` the unit normal from the obstacle toward the link.
F is minus the gradient (in the workspace) of the potential ``U = k_r / 2 (d0 - d)^2``, so the
joint-space force ``Gamma = sum_p J_p(q)^T F_p`` is ``-grad_q`` of ``U_total = sum_p U_p``
(``grad_q d = J_p^T n`` at the witness point). The linear law is used rather than Khatib's
``k_r (1/d - 1/d0) / d^2``: it is bounded at contact and stays defined for negative (penetration)
distances, which prediction and new obstacles produce; the step clamp bounds it anyway.

Internal (contraction) force, in joint space (Quinlan & Khatib 1993, linear spring form):

    f_c,j = k_c (q_{j-1} + q_{j+1} - 2 q_j).

Posture force: ``-k_p (q_j - q_j^ref)``. The tangential component along ``q_{j+1} - q_{j-1}`` is
removed from the total (eband_local_planner's ``suppressTangentialForces``) so nodes do not slide
along the strip.

Evasion (the replanner's repulsive direction, :mod:`elastic.control.evasion`): each close (link,
obstacle)
pair pushes along ``J_p^T n_p`` with the weight ``w = 1/d - 1/d0``, the magnitude of Khatib's
potential (Khatib, "Real-Time Obstacle Avoidance for Manipulators and Mobile Robots", IJRR 1986:
``U = eta/2 (1/d - 1/d0)^2``, so ``w = sqrt(2 U / eta)``), and ``g = sum_p w_p J_p^T n_p``. Unlike
the linear law it grows without bound as ``d -> 0``, so the closest pair dominates the direction;
only the direction is used (the replanner moves along it at full speed).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import LinkDistances

_EPS = 1e-12


def repulsion_magnitude(distance: NDArray, d0: float, k_r: float) -> NDArray:
    """``(...)``: ``k_r max(d0 - d, 0)``, the size of the strip's repulsion at signed distance d.

    The linear law ``F = k_r (d0 - d) n`` of Brock & Khatib 2002 (module docstring).
    """
    return k_r * np.maximum(d0 - distance, 0.0)


def repulsion_potential(dist: LinkDistances, d0: float, k_r: float) -> NDArray:
    """``(N,)``: ``U = sum over links and obstacles of k_r / 2 max(d0 - d, 0)^2`` per node.

    ``dist`` is ``Scene.distances`` for configurations ``(N, n)`` (fields ``(N, n, M)``).
    """
    gap = np.maximum(d0 - dist.distance, 0.0)
    return 0.5 * k_r * np.sum(gap * gap, axis=(-2, -1))


def repulsion_workspace(dist: LinkDistances, d0: float, k_r: float) -> NDArray:
    """``(N, n, M, 2)``: the workspace force ``k_r (d0 - d) n`` on each link's witness point."""
    return repulsion_magnitude(dist.distance, d0, k_r)[..., None] * dist.normal


def external_torques(
    arm: PlanarArm, q: NDArray, dist: LinkDistances, d0: float, k_r: float
) -> NDArray:
    """``(N, n)``: ``Gamma_ext = sum_{link i, obstacle m} J_p(q)^T F_p`` (Brock & Khatib 2002).

    Column k of the point Jacobian of ``p`` on link i >= k is ``perp(p - o_k)``, so
    ``Gamma_k = sum_{i >= k, m} (p_im - o_k) x F_im = T_k - o_k x P_k`` with the suffix sums
    ``T_k = sum_{i >= k, m} p_im x F_im`` and ``P_k = sum_{i >= k, m} F_im`` (2-D cross
    product ``a x b = a_x b_y - a_y b_x``): the same as ``arm.jacobian_at(...)^T F`` in O(n M).

    Args:
        arm: the arm.
        q: ``(N, n)`` configurations.
        dist: ``scene.distances(arm, q, ...)``, fields ``(N, n, M[, 2])``.
        d0: influence distance (length units); k_r: repulsion gain (rad / length^2 per sweep).
    """
    f_world = repulsion_workspace(dist, d0, k_r)  # (N, n, M, 2)
    p = dist.point_link
    torque = np.sum(p[..., 0] * f_world[..., 1] - p[..., 1] * f_world[..., 0], axis=-1)  # (N, n)
    force = np.sum(f_world, axis=-2)  # (N, n, 2)
    t_suffix = np.cumsum(torque[:, ::-1], axis=1)[:, ::-1]
    f_suffix = np.cumsum(force[:, ::-1], axis=1)[:, ::-1]
    origin = arm.fk(q)[:, :-1]  # (N, n, 2): o_k, the joint positions
    return t_suffix - (origin[..., 0] * f_suffix[..., 1] - origin[..., 1] * f_suffix[..., 0])


def external_torques_jacobian(
    arm: PlanarArm, q: NDArray, dist: LinkDistances, d0: float, k_r: float
) -> NDArray:
    """``(N, n)``: :func:`external_torques` via explicit ``arm.jacobian_at`` (a reference)."""
    f_world = repulsion_workspace(dist, d0, k_r)  # (N, n, M, 2)
    joints = arm.fk(q)  # (N, n+1, 2)
    links = np.arange(arm.n)[:, None]  # (n, 1): the link each witness point is attached to
    j_p = arm.jacobian_at(q[:, None, None, :], links, dist.point_link, joints[:, None, None])
    return np.einsum("nimxk,nimx->nk", j_p, f_world)  # J (N, n, M, 2, n), F (N, n, M, 2)


def contraction(q: NDArray, k_c: float) -> NDArray:
    """``(N-2, n)``: ``k_c (q_{j-1} + q_{j+1} - 2 q_j)`` for the interior nodes j = 1..N-2."""
    return k_c * (q[:-2] + q[2:] - 2.0 * q[1:-1])


def suppress_tangential(force: NDArray, q: NDArray) -> NDArray:
    """``(N-2, n)``: the interior forces minus their components along ``q_{j+1} - q_{j-1}``."""
    tangent = q[2:] - q[:-2]
    tt = np.einsum("jk,jk->j", tangent, tangent)
    ft = np.einsum("jk,jk->j", force, tangent)
    return force - (ft / np.maximum(tt, _EPS))[:, None] * tangent


def evasion_weight(distance: NDArray, d0: float, floor: float = 1e-3) -> NDArray:
    """``(...)``: ``w = 1 / max(d, floor) - 1 / d0`` where ``d < d0``, else 0.

    The magnitude of Khatib's (1986) potential ``U = eta/2 (1/d - 1/d0)^2`` (module docstring).
    ``floor`` (length units, > 0) keeps the weight finite at contact and for penetration; a nan
    distance gets weight 0 (it pushes nowhere).
    """
    close = distance < d0
    return np.where(close, 1.0 / np.maximum(distance, floor) - 1.0 / d0, 0.0)


def evasion_direction(arm: PlanarArm, q: NDArray, dist: LinkDistances, d0: float) -> NDArray:
    """``(n,)``: ``g = sum_p w_p J_p(q)^T n_p``, the evasion's joint-space repulsive direction.

    Args:
        arm: the arm.
        q: ``(n,)`` one configuration.
        dist: ``scene.distances(arm, q, ...)``, fields ``(n, M[, 2])``: witness point ``p`` on each
            link and unit normal ``n_p`` from the obstacle toward it.
        d0: influence distance (length units, > 0); pairs at ``d >= d0`` do not contribute.

    With ``w_p`` :func:`evasion_weight` (Khatib 1986). Zero when no pair is within ``d0``.
    """
    d = dist.distance  # (n, M)
    if not np.any(d < d0):
        return np.zeros(arm.n)
    w = evasion_weight(d, d0)
    link = np.broadcast_to(np.arange(arm.n)[:, None], d.shape)
    jac = arm.jacobian_at(q, link, dist.point_link)  # (n, M, 2, n)
    torque = np.einsum("lmxk,lmx->lmk", jac, dist.normal)
    return np.einsum("lm,lmk->k", w, torque)
