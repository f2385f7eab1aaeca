"""The compiled path of :func:`bezier.ik.track`: :mod:`bezier._kernels_ik`, one curve per call.

It agrees with the numpy reference in :mod:`bezier.ik` to rounding (the tests compare them).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from elastic import clearance_compiled

if TYPE_CHECKING:
    from bezier.ik import IKParams, Limits, Tracked
    from elastic.arm import PlanarArm
    from elastic.clearance import ClearanceKernel

_EMPTY: list[Any] = []


def _empty_scene(arm: PlanarArm) -> tuple:
    """The compiled repulsion's scene arguments for a scene without obstacles."""
    from elastic.scene import Scene

    if not _EMPTY:
        _EMPTY.append({})
    key = tuple(arm.lengths.tolist())
    cache = _EMPTY[0]
    if key not in cache:
        cache[key] = clearance_compiled._args(Scene([]).kernel(arm))
    return cache[key]


def track(
    arm: PlanarArm,
    kernel: ClearanceKernel | None,
    points: NDArray,
    start: NDArray,
    goal: NDArray,
    params: IKParams,
    limits: Limits,
    margin: float,
    home_gap_max: float,
) -> Tracked:
    """:func:`bezier.ik.track` by the compiled kernel."""
    from bezier import _kernels_ik
    from bezier.ik import LIMIT_BAND, Tracked

    k, d = points.shape[:2]
    n = arm.n
    total = d + params.home_iterations
    scene = _empty_scene(arm) if kernel is None else clearance_compiled._args(kernel)
    band = LIMIT_BAND * np.where(limits.limited, limits.upper - limits.lower, 0.0)
    lim = (
        np.ascontiguousarray(limits.lower, dtype=float),
        np.ascontiguousarray(limits.upper, dtype=float),
        np.ascontiguousarray(limits.lower + band, dtype=float),
        np.ascontiguousarray(limits.upper - band, dtype=float),
    )
    gains = (
        float(params.damping), float(params.max_step), float(params.obstacle_gain),
        float(params.influence_distance), float(params.posture_gain), float(params.limit_gain),
        1.0 if limits.limited.any() else 0.0, float(params.home_gain), float(params.tolerance),
        float(margin), float(home_gap_max),
    )  # fmt: skip
    base = np.asarray(getattr(arm, "base", np.zeros(2)), dtype=float)
    lengths = np.ascontiguousarray(arm.lengths, dtype=float)
    q = np.empty((k, total, n))
    err = np.empty((k, total))
    rows = np.empty(k, dtype=int)
    status = np.empty(k, dtype=int)
    start_c = np.ascontiguousarray(start, dtype=float)
    goal_c = np.ascontiguousarray(goal, dtype=float)
    fn: Any = _kernels_ik.track  # a numba dispatcher
    for c in range(k):
        rows[c], status[c] = fn(
            np.ascontiguousarray(points[c], dtype=float), start_c, goal_c, lengths, base, lim,
            gains, int(params.iterations), int(params.home_iterations), scene, q[c], err[c],
        )  # fmt: skip
    return Tracked(q, err, rows, status)
