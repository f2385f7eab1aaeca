"""The strip's task-consistent option: the end-effector path is kept, obstacles move the posture.

Brock & Khatib ("Elastic Strips", IJRR 2002, section 4, task consistency, after Khatib's
operational-space formulation) keep the task while the strip deforms: the forces on a node act in
the null space of its task Jacobian and the task is restored by its own term. For a planar arm
whose task is the end effector's position ``x(q)`` (``(2,)``), with ``J`` its ``(2, n)``
Jacobian, the step of interior node j is taken along

    Gamma_task = N Gamma + J^+ (x_ref - x(q_j)),     N = I - J^+ J,   J^+ = J^T (J J^T)^{-1},

``Gamma`` the strip's total force (repulsion, contraction, posture, tangent removed) and
``x_ref`` the end effector of the node's posture target (``ElasticStrip.references``: the initial
plan, interpolated where nodes were inserted). ``J N = 0``, so the forces do not move the end
effector to first order; the second term is a Gauss-Newton step back onto the path, which removes
the second-order drift of the steps. The strip's clamp, anti-oscillation factor and clearance test
apply to ``Gamma_task`` as to ``Gamma``. Near a singularity (``det(J J^T)`` below ``1e-10`` times
its scale) ``(J J^T + lambda^2 I)^{-1}`` replaces the inverse, ``lambda =`` :data:`DAMPING`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from elastic.geometry.arm import PlanarArm

DAMPING = 0.05
"""lambda (length units) of the damped inverse near singular configurations."""
_SINGULAR = 1e-10


def solve2(a: NDArray, b: NDArray) -> NDArray:
    """``(..., 2)``: ``a^{-1} b`` for symmetric ``a (..., 2, 2)`` by the closed form."""
    p, r, s = a[..., 0, 0], a[..., 0, 1], a[..., 1, 1]
    det = p * s - r * r
    x = (s * b[..., 0] - r * b[..., 1]) / det
    y = (p * b[..., 1] - r * b[..., 0]) / det
    return np.stack((x, y), axis=-1)


def _gram(jac: NDArray, damping: float) -> NDArray:
    """``J J^T (..., 2, 2)``, damped by ``damping^2 I`` where it is singular."""
    jjt = jac @ np.swapaxes(jac, -1, -2)
    det = jjt[..., 0, 0] * jjt[..., 1, 1] - jjt[..., 0, 1] ** 2
    scale = (jjt[..., 0, 0] + jjt[..., 1, 1]) ** 2
    singular = ~(det > _SINGULAR * scale)
    if np.any(singular):
        jjt[..., 0, 0] += np.where(singular, damping * damping, 0.0)
        jjt[..., 1, 1] += np.where(singular, damping * damping, 0.0)
    return jjt


def pseudo_inverse_apply(jac: NDArray, e: NDArray, damping: float = DAMPING) -> NDArray:
    """``(..., n)``: ``J^+ e = J^T (J J^T)^{-1} e`` for ``J (..., 2, n)``, ``e (..., 2)``."""
    return np.einsum("...xk,...x->...k", jac, solve2(_gram(jac, damping), e))


def project_null(jac: NDArray, z: NDArray, damping: float = DAMPING) -> NDArray:
    """``(..., n)``: ``N z = z - J^+ J z``, the part of ``z (..., n)`` that keeps the task.

    ``J (..., 2, n)``; damped where ``J J^T`` is singular (module docstring).
    """
    jz = np.einsum("...xk,...k->...x", jac, z)
    return z - pseudo_inverse_apply(jac, jz, damping)


def task_consistent_force(
    arm: PlanarArm, q: NDArray, force: NDArray, reference: NDArray
) -> NDArray:
    """``(N, n)``: ``N Gamma + J^+ (x(reference) - x(q))`` per node (module docstring).

    Args:
        arm: the robot.
        q: ``(N, n)`` the nodes.
        force: ``(N, n)`` the strip's force on them.
        reference: ``(N, n)`` their posture targets, whose end effectors are the path kept.
    """
    jac = arm.jacobian(q)
    e = arm.end_effector(reference) - arm.end_effector(q)
    return project_null(jac, force) + pseudo_inverse_apply(jac, e)
