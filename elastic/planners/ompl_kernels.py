"""Compiled clearance of one configuration, for the OMPL planner's per-state callbacks (numba; see
:mod:`elastic.jit`).

OMPL asks for one state at a time, from C++; a numba call with a handful of array arguments
costs a microsecond or two, where the batched :class:`~elastic.geometry.clearance.
ClearanceKernel` costs some 15 us whatever the batch. :func:`clearance` is that kernel's
arithmetic for one configuration in a static scene: link k from ``a_k`` along ``e_k = l_k (cos
theta_k, sin theta_k)``, each disc at ``|c - a_k - s e_k| - r - r_k`` and each polygon at the
segment-polygon distance less ``r_k``, by the inlined helpers of
:mod:`elastic.geometry.distance_kernels`.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from elastic.geometry.distance_kernels import point_segment, segment_polygon

_njit = numba.njit(cache=True, nogil=True, error_model="numpy")  # IEEE division


@_njit
def clearance(q, links, discs, sat):
    """The signed clearance of configuration ``q (n,)`` (rad): the least over the links of
    ``links (n, 2)`` (length, radius) to the discs ``discs (Mc, 3)`` (centre x, y, radius) and the
    polygons of ``sat (9, Mp, V)`` (the separating-axis data of
    :func:`elastic.geometry.distance_kernels.prepare_sat`, stacked), obstacles relative to the
    arm's base; ``inf`` without obstacles, NaN when a joint value is not finite."""
    total = 0.0
    for k in range(q.shape[0]):
        total += q[k]
    if not total - total == 0.0:
        return np.nan
    vxs, vys, exs, eys, inv_e, nxs, nys, pmins, pmaxs = (
        sat[0], sat[1], sat[2], sat[3], sat[4], sat[5], sat[6], sat[7], sat[8]
    )  # fmt: skip
    x = y = theta = 0.0
    best = np.inf
    for k in range(q.shape[0]):
        theta += q[k]
        length, lr = links[k, 0], links[k, 1]
        ex, ey = length * math.cos(theta), length * math.sin(theta)
        inv = 1.0 / (length * length)
        for j in range(discs.shape[0]):
            d = point_segment(discs[j, 0], discs[j, 1], x, y, ex, ey, inv)[0]
            best = min(best, (d - discs[j, 2]) - lr)
        root = math.sqrt(inv)
        for j in range(vxs.shape[0]):
            d = segment_polygon(j, x, y, ex, ey, inv, root, 0.0, 0.0, vxs, vys, exs, eys, inv_e,
                                nxs, nys, pmins, pmaxs)  # fmt: skip
            best = min(best, d - lr)
        x += ex
        y += ey
    return best
