"""The arm against itself: distances between non-adjacent link capsules, and their repulsion.

With ``PlanarArm(self_collision=True)`` every pair of links ``(i, j)`` with ``j >= i + 2``
(:attr:`~elastic.geometry.arm.PlanarArm.self_pairs`; adjacent links share a joint and always touch)
is
checked. The self-distance of a configuration is the least surface distance over the pairs,

    s(q) = min_{(i, j)} dist(seg_i, seg_j) - r_i - r_j,

where two segments that cross are at distance 0 and otherwise at the least of their four end
point to segment distances. :meth:`elastic.geometry.clearance.ClearanceKernel.clearance` takes it
as one
more term of the clearance's minimum, so every certificate respects it: the bubble bound
``sum_k R_k |dq_k|`` also bounds how far link j moves relative to link i (only joints
``i+1..j`` move it, with lever arms at most ``R_k``), so the self-distance changes no faster than
the obstacle clearance along a joint-space segment (:func:`elastic.planners.certify.bubble_bound`).

The strip's repulsion includes it (:func:`self_repulsion`): the pair's potential
``U = k_r / 2 max(d0 - s_ij, 0)^2`` (the law of :mod:`elastic.strip.forces`) with witness ``p`` on
link
j, ``p'`` on link i and ``n = (p - p') / |p - p'|`` gives the force ``F = k_r (d0 - s_ij) n`` on
``p`` and ``-F`` on ``p'``, so ``Gamma = J_p^T F - J_p'^T F``: joints ``k <= i`` move both points
alike and get ``(p - p') x F = 0``, joints ``i < k <= j`` get ``(p - o_k) x F``. Crossing
centrelines have no normal and exert no force (the certificate still refuses them).
The evasion's repulsive direction (:mod:`elastic.control.evasion`) adds the same pairs with Khatib's
weight ``w = 1/s - 1/d0`` (:func:`self_evasion_direction`, as
:func:`elastic.strip.forces.evasion_direction` for obstacles); its candidates are certified, and the
certificate refuses a self-collision whatever the direction.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from elastic import jit
from elastic.geometry.kinematics import PlanarArm
from elastic.geometry.segment_point import point_segment_xy


def _cross(ax: NDArray, ay: NDArray, bx: NDArray, by: NDArray) -> NDArray:
    return ax * by - ay * bx


def _point_segment(
    px: NDArray, py: NDArray, ax: NDArray, ay: NDArray, dx: NDArray, dy: NDArray
) -> tuple[NDArray, NDArray, NDArray]:
    """``(distance, x, y)``: from point p to the segment ``a -> a + d`` and its nearest point
    ``a + s d`` (:func:`elastic.geometry.segment_point.point_segment_xy`)."""
    d, s, _, _ = point_segment_xy(px, py, ax, ay, dx, dy)
    return d, ax + s * dx, ay + s * dy


def pair_distances(arm: PlanarArm, q: NDArray) -> tuple[NDArray, NDArray, NDArray]:
    """``(distance (..., P), p (..., P, 2), p' (..., P, 2))`` for ``q (..., n)``: each
    self-pair's surface distance, its witness on link j and on link i (numpy reference).

    Crossing centrelines: distance ``-(r_i + r_j)`` and ``p' = p`` (no normal).
    """
    pairs = arm.self_pairs
    ax, ay, bx, by = arm.segment_xy(q)
    i, j = pairs[:, 0], pairs[:, 1]
    aix, aiy, dix, diy = ax[..., i], ay[..., i], bx[..., i] - ax[..., i], by[..., i] - ay[..., i]
    ajx, ajy, djx, djy = ax[..., j], ay[..., j], bx[..., j] - ax[..., j], by[..., j] - ay[..., j]
    # Four candidates: link j's end points to link i (p on j), link i's end points to link j.
    cands = []
    for px, py in ((ajx, ajy), (ajx + djx, ajy + djy)):
        d, x, y = _point_segment(px, py, aix, aiy, dix, diy)
        cands.append((d, px, py, x, y))
    for px, py in ((aix, aiy), (aix + dix, aiy + diy)):
        d, x, y = _point_segment(px, py, ajx, ajy, djx, djy)
        cands.append((d, x, y, px, py))
    stacked = np.stack([np.stack(c, axis=-1) for c in cands], axis=-2)  # (..., P, 4, 5)
    pick = np.argmin(stacked[..., 0], axis=-1)[..., None, None]
    best = np.take_along_axis(stacked, pick, axis=-2)[..., 0, :]  # (..., P, 5)
    c1 = _cross(djx, djy, aix - ajx, aiy - ajy)
    c2 = _cross(djx, djy, aix + dix - ajx, aiy + diy - ajy)
    c3 = _cross(dix, diy, ajx - aix, ajy - aiy)
    c4 = _cross(dix, diy, ajx + djx - aix, ajy + djy - aiy)
    crossing = (c1 * c2 < 0) & (c3 * c4 < 0)
    centre = np.where(crossing, 0.0, best[..., 0])
    radii = arm.link_radii
    p = best[..., 1:3]
    p_other = np.where(crossing[..., None], p, best[..., 3:5])
    return centre - radii[i] - radii[j], p, p_other


def self_clearance(arm: PlanarArm, q: NDArray) -> NDArray:
    """``(...)`` the self-distance ``s(q)`` of ``q (..., n)``; ``+inf`` without self-pairs."""
    q = np.asarray(q, dtype=float)
    if not arm.self_pairs.size:
        return np.full(q.shape[:-1], np.inf)
    if jit.compiled():
        k = _kernels()
        flat = jit.kernel_array(q.reshape(-1, q.shape[-1]))
        out = np.empty(len(flat))
        kernel: Any = k.self_clearance  # a numba dispatcher
        kernel(flat, *_args(arm), out)
        return out.reshape(q.shape[:-1])
    return np.min(pair_distances(arm, q)[0], axis=-1)


def self_repulsion(
    arm: PlanarArm, q: NDArray, d0: float, k_r: float
) -> tuple[NDArray, NDArray | None]:
    """``(s (K,), torques (K, n) or None)`` for ``q (K, n)``: the self-distance and the joint
    torques of the self-pairs' repulsion (module docstring); None when no pair is within ``d0``.
    """
    q = np.asarray(q, dtype=float)
    if not arm.self_pairs.size:
        return np.full(len(q), np.inf), None
    if jit.compiled():
        k = _kernels()
        flat = jit.kernel_array(q)
        clear, ext = np.empty(len(flat)), np.zeros(flat.shape)
        kernel: Any = k.self_repulsion  # a numba dispatcher
        close = kernel(flat, *_args(arm), float(d0), float(k_r), clear, ext)
        return clear, ext if close else None
    dist, p, p_other = pair_distances(arm, q)  # (K, P), (K, P, 2)
    clear = np.min(dist, axis=-1)
    if not np.any(dist < d0):
        return clear, None
    g = p - p_other
    norm = np.hypot(g[..., 0], g[..., 1])
    mag = np.where((dist < d0) & (norm > 0), k_r * (d0 - dist), 0.0)
    f = g * (mag / np.where(norm > 0, norm, 1.0))[..., None]  # (K, P, 2)
    joints = arm.fk(q)[..., :-1, :]  # (K, n, 2): o_k
    r = p[..., None, :, :] - joints[..., :, None, :]  # (K, n, P, 2): p - o_k
    moment = r[..., 0] * f[..., None, :, 1] - r[..., 1] * f[..., None, :, 0]  # (K, n, P)
    k = np.arange(arm.n)[:, None]
    acts = (k > arm.self_pairs[:, 0]) & (k <= arm.self_pairs[:, 1])  # (n, P): i < k <= j
    return clear, np.sum(moment * acts, axis=-1)


_MODULE: list[Any] = []


def _kernels() -> Any:
    """:mod:`elastic.geometry.self_collision_kernels`, imported on first use (it imports numba)."""
    if not _MODULE:
        from elastic.geometry import self_collision_kernels as _kernels_self

        _MODULE.append(_kernels_self)
    return _MODULE[0]


def _args(arm: PlanarArm) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """The compiled kernels' arm arguments: base, lengths, radii, pairs (built once per arm
    geometry, each at the one array type of :func:`elastic.jit.kernel_array`: an arm unpickled
    from a plan worker, with a strip, has writable arrays where the loop's are read-only, and
    the kernels met a second specialisation, compiled inside the tick, 1.2-2.8 s on a 3link
    episode)."""
    key = arm.cache_key
    got = _ARGS.get(key)
    if got is None:
        got = _ARGS[key] = (
            jit.kernel_array(arm.base),
            jit.kernel_array(arm.lengths),
            jit.kernel_array(arm.link_radii),
            jit.kernel_array(arm.self_pairs, np.int64),
        )
    return got


_ARGS: dict[tuple, tuple[NDArray, NDArray, NDArray, NDArray]] = {}
