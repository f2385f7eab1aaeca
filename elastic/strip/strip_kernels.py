"""Compiled steps of the strip's deformation sweep (numba; see :mod:`elastic.jit`).

:func:`steps` is :func:`elastic.strip.deform.steps` (with
:func:`~elastic.strip.deform.interior_force`, :func:`elastic.strip.forces.contraction` and
:func:`elastic.strip.forces.suppress_tangential`) in one call: the same operations per node, in
loops; the numpy path in :mod:`elastic.strip.deform` is the reference, which the tests compare it
with.
"""

from __future__ import annotations

import numba
import numpy as np

_njit = numba.njit(cache=True, nogil=True, error_model="numpy")  # IEEE division


@_njit
def steps(q, ext, has_ext, ref, posture_gain, k_c, alpha, prev, factors, relaxed, step, new_alpha):
    """Fill ``step (N-2, n)`` and ``new_alpha (N-2,)``, overwrite ``prev[1:-1]`` with the
    interior forces; False when every step is below ``relaxed`` (rad).

    ``Gamma_j = k_c (q_{j-1} + q_{j+1} - 2 q_j) + ext_j - k_p (q_j - ref_j)`` with its component
    along ``q_{j+1} - q_{j-1}`` removed; ``alpha_j`` halves (at least ``min_step_factor``) when
    ``Gamma_j . prev_j < 0``, else grows by ``step_growth`` up to 1; the step is ``Gamma_j``
    scaled to ``min(alpha_j max_step, neighbour_step min(gap_{j-1}, gap_j)) / |Gamma_j|_inf``,
    at most ``alpha_j``. ``factors = (min_step_factor, step_growth, max_step, neighbour_step)``.
    """
    min_factor, growth, max_step, neighbour = factors
    count, n = q.shape[0] - 2, q.shape[1]
    gamma = np.empty(n)
    moves = False
    nan = False  # the reference's max over the nodes is nan then: no step
    for j in range(count):
        tt = 0.0
        ft = 0.0
        for k in range(n):
            g = k_c * (q[j, k] + q[j + 2, k] - 2.0 * q[j + 1, k])
            if has_ext:
                g += ext[j + 1, k]
            if posture_gain:
                g -= posture_gain * (q[j + 1, k] - ref[j + 1, k])
            gamma[k] = g
            t = q[j + 2, k] - q[j, k]
            tt += t * t
            ft += g * t
        ratio = ft / max(tt, 1e-12)
        dot = 0.0
        biggest = 0.0
        gap_a = 0.0
        gap_b = 0.0
        for k in range(n):
            gamma[k] = gamma[k] - ratio * (q[j + 2, k] - q[j, k])
            dot += gamma[k] * prev[j + 1, k]
            biggest = max(biggest, abs(gamma[k]))
            gap_a = max(gap_a, abs(q[j + 1, k] - q[j, k]))
            gap_b = max(gap_b, abs(q[j + 2, k] - q[j + 1, k]))
        a = alpha[j + 1]
        a = max(0.5 * a, min_factor) if dot < 0 else min(1.0, a * growth)
        new_alpha[j] = a
        scale = min(a * max_step, neighbour * min(gap_a, gap_b)) / max(biggest, 1e-300)
        scale = min(scale, a)
        size = biggest * scale
        moves = moves or size > relaxed
        nan = nan or size != size
        for k in range(n):
            prev[j + 1, k] = gamma[k]
            step[j, k] = gamma[k] * scale
    return moves and not nan
