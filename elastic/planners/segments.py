"""Batched certificates of straight joint-space segments in one scene, and greedy shortcutting.

A segment ``q_a -> q_b`` is free when the bubble bound (Quinlan & Khatib 1993;
:func:`elastic.planners.certify.bubble_bound`) holds,

    sum_k R_k |q_b,k - q_a,k| < rho_a + rho_b          (rho = clearance - margin at the ends),

or, where it fails, when both halves are free (the midpoint's rho computed), recursively to a
depth limit: a piece still unproven there, or a midpoint with ``rho <= 0`` (or NaN), fails the
segment. :func:`segments_free` is the numpy reference, one verdict per independent segment;
:class:`SegmentChecker` takes the compiled kernels of :mod:`elastic.planners.segment_kernels`
where they apply (the same verdicts: their clearance is ``ClearanceKernel``'s arithmetic). The
grid search certifies its edges and connectors with it, RRT-Connect its motions, and
:func:`shortcut` its jumps (one compiled call; :func:`shortcut_reference` in numpy).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from elastic import jit
from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Scene

EDGE_DEPTH = 6  # bisection depth of grid edges, connectors and motions (2^6 pieces at most)
SHORTCUT_CANDIDATES = 24  # rows tried per shortcut jump
SHORTCUT_DEPTH = 8
Clearance = Callable[[NDArray], NDArray]
"""A batched clearance: configurations ``(K, n)`` -> ``(K,)`` (length units)."""


def segments_free(
    clearance: Clearance,
    reach: NDArray,
    qa: NDArray,
    qb: NDArray,
    rho_a: NDArray,
    rho_b: NDArray,
    margin: float,
    max_depth: int,
) -> NDArray:
    """``(E,)`` bool: each segment ``qa[e] -> qb[e]`` (``(E, n)``, rad) is proven free.

    ``clearance`` maps ``(K, n)`` to ``(K,)`` (length units), ``reach`` ``(n,)`` is the arm's
    (:attr:`PlanarArm.reach`), ``rho_a``, ``rho_b`` ``(E,)`` the clearances minus ``margin`` at
    the ends (> 0 to pass). Pieces failing ``sum_k R_k |dq_k| < rho_a + rho_b`` are halved up to
    ``max_depth`` times, all segments' pieces in one batch per level (module docstring).
    """
    n_seg = len(qa)
    ok = (rho_a > 0) & (rho_b > 0)
    owner = np.flatnonzero(ok)
    qa, qb, ra, rb = qa[owner], qb[owner], rho_a[owner], rho_b[owner]
    unresolved = np.zeros(n_seg, dtype=bool)
    for depth in range(max_depth + 1):
        need = np.abs(qb - qa) @ reach >= ra + rb
        owner, qa, qb, ra, rb = (x[need] for x in (owner, qa, qb, ra, rb))
        if owner.size == 0:
            break
        if depth == max_depth:
            unresolved[owner] = True
            break
        qm = 0.5 * (qa + qb)
        rm = clearance(qm) - margin
        bad = np.zeros(n_seg, dtype=bool)
        bad[owner[~(rm > 0)]] = True  # NaN counts as collision
        ok &= ~bad
        keep = ~bad[owner]
        owner, qa, qb, ra, rb, qm, rm = (x[keep] for x in (owner, qa, qb, ra, rb, qm, rm))
        owner = np.concatenate((owner, owner))
        qa, qb = np.concatenate((qa, qm)), np.concatenate((qm, qb))
        ra, rb = np.concatenate((ra, rm)), np.concatenate((rm, rb))
    return ok & ~unresolved


def kernel_geometry(arm: PlanarArm, scene: Scene) -> tuple | None:
    """The compiled kernels' arrays for ``arm`` (any number of links) in ``scene``: ``(lengths
    (n,), link radii (n,), base (2,), disc centres (Mc, 2), disc radii (Mc,), sat)``, ``sat`` the
    polygons' separating-axis data (:func:`elastic.geometry.distance_kernels.prepare_sat`); None
    where the kernels do not apply (kernels off, self-collision pairs, a non-finite scene)."""
    if not jit.compiled() or arm.self_pairs.size:
        return None
    pk = scene.packed
    if not all(np.isfinite(a).all() for a in pk[:-1]):
        return None
    if len(pk.polygon_index):
        from elastic.geometry import distance_kernels

        # as ClearanceKernel's own call, so the kernel has one specialisation
        sat = tuple(distance_kernels.prepare_sat(jit.kernel_array(pk.polygon_vertices)))
    else:
        sat = (np.zeros((0, 0)),) * 9
    centers = jit.kernel_array(pk.circle_center.reshape(-1, 2))
    return (
        jit.kernel_array(arm.lengths),
        jit.kernel_array(arm.link_radii),
        jit.kernel_array(arm.base),
        centers,
        jit.kernel_array(pk.circle_radius),
        sat,
    )


def _kernel_array(a: NDArray) -> NDArray:
    """:func:`elastic.jit.kernel_array` of a float array, without its cost when ``a`` is already
    one (C-contiguous, writable float64): the checker's internal calls pass such arrays."""
    f = a.flags
    if a.dtype == np.float64 and f.c_contiguous and f.writeable:
        return a
    return jit.kernel_array(a)


class SegmentChecker:
    """Clearances less the margin and segment certificates of ``arm`` in ``scene``: the compiled
    kernels where :func:`kernel_geometry` applies, else ``Scene.clearance`` and
    :func:`segments_free`.

    Attributes:
        geo: the kernels' arrays, or None on the numpy path.
    """

    def __init__(self, arm: PlanarArm, scene: Scene, margin: float) -> None:
        self.arm, self.scene, self.margin = arm, scene, float(margin)
        self.geo = kernel_geometry(arm, scene)
        self.reach = jit.kernel_array(arm.reach)

    def clearance(self, q: NDArray) -> NDArray:
        """``(K,)`` ``Scene.clearance`` of ``q (K, n)`` (length units; the arm's own terms too)."""
        return self.scene.clearance(self.arm, q)

    def rho(self, q: NDArray) -> NDArray:
        """``(K,)`` the clearance of ``q (K, n)`` less the margin."""
        if self.geo is None:
            return self.clearance(q) - self.margin
        from elastic.planners import segment_kernels as k

        return k.configs_rho(_kernel_array(q), self.geo, self.margin)

    def free(
        self, qa: NDArray, qb: NDArray, ra: NDArray, rb: NDArray, depth: int = EDGE_DEPTH
    ) -> NDArray:
        """``(E,)`` bool: :func:`segments_free` of ``qa -> qb`` (``(E, n)``; ``qa`` may be one
        ``(n,)`` row for all), ``ra``, ``rb`` ``(E,)`` the ends' rho, bisected to ``depth``."""
        qa = np.broadcast_to(qa, qb.shape)
        if self.geo is None:
            return segments_free(self.clearance, self.reach, qa, qb, ra, rb, self.margin, depth)
        from elastic.planners import segment_kernels as k

        qa, qb, ra, rb = (_kernel_array(x) for x in (qa, qb, ra, rb))
        return k.segments_free(qa, qb, ra, rb, self.reach, self.geo, self.margin, int(depth))


def shortcut(check: SegmentChecker, rows: NDArray) -> NDArray:
    """Greedy shortcutting of ``rows (K, n)``: from row i jump to the farthest of a few later rows
    whose straight segment ``check`` certifies (depth ``SHORTCUT_DEPTH``).

    Candidates are ``SHORTCUT_CANDIDATES`` rows spread over the rest of the path (always
    including the last); the first and last rows are kept. One compiled call
    (:func:`elastic.planners.segment_kernels.shortcut`) where the checker's kernels apply, else
    :func:`shortcut_reference`: the same rows.
    """
    if check.geo is None:
        return shortcut_reference(check, rows)
    from elastic.planners import segment_kernels as k

    rows = _kernel_array(rows)
    rho = check.rho(rows)
    keep = k.shortcut(rows, rho, check.reach, check.geo, check.margin, SHORTCUT_CANDIDATES,
                      SHORTCUT_DEPTH)  # fmt: skip
    return rows[keep]


def shortcut_reference(check: SegmentChecker, rows: NDArray) -> NDArray:
    """:func:`shortcut` in numpy: each row's candidates ``np.unique(np.linspace(i + 1, K - 1,
    SHORTCUT_CANDIDATES).round())`` above ``i + 1``, certified in one batch by ``check``."""
    rho = check.rho(rows)
    out = [0]
    i, last = 0, len(rows) - 1
    while i < last:
        cand = np.unique(np.linspace(i + 1, last, SHORTCUT_CANDIDATES).round().astype(int))
        cand = cand[cand > i + 1]
        nxt = i + 1
        if cand.size:
            ok = check.free(rows[i], rows[cand], np.full(cand.size, rho[i]), rho[cand],
                            SHORTCUT_DEPTH)  # fmt: skip
            if np.any(ok):
                nxt = int(cand[ok].max())
        out.append(nxt)
        i = nxt
    return rows[out]
