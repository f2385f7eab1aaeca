"""The compiled path of :func:`bezier.ik.track`: :mod:`bezier._kernels_ik`, one curve per call.

Its arguments and result are the types of :mod:`bezier.ik_types`. It agrees with the numpy
reference in :mod:`bezier.ik` to rounding (the tests compare them).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from bezier.ik_types import LIMIT_BAND, IKParams, Limits, Tracked
from elastic.geometry import clearance_compiled

if TYPE_CHECKING:
    from elastic.geometry.arm import PlanarArm
    from elastic.geometry.clearance import ClearanceKernel

_EMPTY: dict[tuple[float, ...], tuple] = {}


def _empty_scene(arm: PlanarArm) -> tuple:
    """The compiled repulsion's scene arguments for a scene without obstacles (cached)."""
    from elastic.geometry.scene import Scene

    key = tuple(arm.lengths.tolist())
    if key not in _EMPTY:
        _EMPTY[key] = clearance_compiled._args(Scene([]).kernel(arm))
    return _EMPTY[key]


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
    first: int,
    res: float,
) -> Tracked:
    """:func:`bezier.ik.track` by the compiled kernel: curves ``first..`` in order, up to the
    first that tracks with steps at most ``res``; the others get status -1."""
    from bezier import _kernels_ik  # numba is imported only on this path

    k, d = points.shape[:2]
    n = arm.n
    total = d + params.home_iterations
    scene = _empty_scene(arm) if kernel is None else clearance_compiled._args(kernel)
    band = LIMIT_BAND * np.where(limits.limited, limits.upper - limits.lower, 0.0)
    lim = np.ascontiguousarray(
        np.stack((limits.lower, limits.upper, limits.lower + band, limits.upper - band)),
        dtype=float,
    )
    gains = np.array([
        params.damping, params.max_step, params.obstacle_gain, params.influence_distance,
        params.posture_gain, params.limit_gain, 1.0 if limits.limited.any() else 0.0,
        params.home_gain, params.tolerance, margin, home_gap_max,
    ], dtype=float)  # fmt: skip
    base = np.array(arm.base, dtype=float)
    q = np.empty((k, total, n))
    err = np.empty((k, total))
    rows = np.empty(k, dtype=np.int64)
    status = np.empty(k, dtype=np.int64)
    steps = np.empty(k)
    fn: Any = _kernels_ik.track  # a numba dispatcher
    winner = fn(
        np.ascontiguousarray(points, dtype=float), np.ascontiguousarray(start, dtype=float),
        np.ascontiguousarray(goal, dtype=float), np.ascontiguousarray(arm.lengths, dtype=float),
        base, lim, gains, int(params.iterations), int(params.home_iterations), scene, int(first),
        float(res), q, err, rows, status, steps,
    )  # fmt: skip
    return Tracked(q, err, rows, status, steps, int(winner))
