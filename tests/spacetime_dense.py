"""An independent dense check of a timed motion against the inflated prediction (tests only).

It samples the motion every ``step`` seconds (1 ms by default), interpolating the rows itself
(``np.interp`` per joint, not ``TimedMotion.at``), and measures each sample against
``scene.predict(t)`` with ``Scene.clearance_per_obstacle`` (no time offsets, no bubble bounds),
less the margin computed here from its formula: ``eps + min(f v t, a t^2 / 2)`` for an obstacle
without a path (``v`` its ``speed``), ``eps`` for one with a path. The arm's own terms (self
distance, joint limits) come from ``Scene([]).clearance``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from elastic import PlanarArm, Scene


def interpolate(times: NDArray, configs: NDArray, t: NDArray) -> NDArray:
    """``(T, n)`` the piecewise-linear motion at ``t (T,)``, held past its ends."""
    return np.stack([np.interp(t, times, configs[:, i]) for i in range(configs.shape[1])], -1)


def margin_of(scene: Scene, t: float, eps: float, accel: float, factor_v: float) -> NDArray:
    """``(M,)`` the margin of every obstacle at look-ahead ``t`` (s)."""
    out = []
    for o in scene.obstacles:
        grow = 0.0 if o.path is not None or t <= 0 else min(factor_v * o.speed * t,
                                                             accel * t * t / 2)  # fmt: skip
        out.append(eps + grow)
    return np.array(out)


def dense_margin(
    arm: PlanarArm,
    scene: Scene,
    times: NDArray,
    configs: NDArray,
    eps: float = 0.05,
    accel: float = 1.0,
    factor_v: float = 2.0,
    step: float = 1e-3,
) -> tuple[float, float]:
    """``(least margin, its time)`` over the samples ``0, step, ...`` and the last row's time:
    ``min_j d_j - delta_j`` and the arm's own clearance (NaN counts as -inf)."""
    ts = np.append(np.arange(0.0, times[-1], step), times[-1])
    qs = interpolate(times, configs, ts)
    own = Scene([]).clearance(arm, qs)
    worst, when = np.inf, 0.0
    for t, q, o in zip(ts, qs, own, strict=True):
        values = np.array([o])
        if len(scene):
            d = scene.predict(float(t)).clearance_per_obstacle(arm, q)
            values = np.append(d - margin_of(scene, float(t), eps, accel, factor_v), o)
        value = float(np.min(values))  # NaN propagates
        if np.isnan(value):
            value = -np.inf
        if value < worst:
            worst, when = float(value), float(t)
    return worst, when
