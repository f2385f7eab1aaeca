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


def dense_margin_discs(
    arm: PlanarArm,
    scene: Scene,
    times: NDArray,
    configs: NDArray,
    eps: float = 0.05,
    accel: float = 1.0,
    factor_v: float = 2.0,
    step: float = 1e-3,
) -> tuple[float, float]:
    """:func:`dense_margin` for a scene of discs moving at constant velocity (no paths),
    vectorised over the samples and computed from scratch: forward kinematics
    ``theta_i = q_0 + ... + q_i``, each disc's predicted centre ``c + v t``, the distance from it
    to each link's centreline segment less the disc's and the link's radius, less the margin.
    The arm's own terms (self distance, joint limits) still come from ``Scene([]).clearance``."""
    if any(o.path is not None or not hasattr(o, "radius") or hasattr(o, "vertices")
           for o in scene.obstacles):  # fmt: skip
        raise ValueError("dense_margin_discs takes discs at constant velocity only")
    ts = np.append(np.arange(0.0, times[-1], step), times[-1])
    qs = interpolate(times, configs, ts)  # (T, n)
    theta = np.cumsum(qs, axis=1)
    steps = np.stack((np.cos(theta), np.sin(theta)), -1) * np.asarray(arm.lengths)[:, None]
    joints = np.concatenate((np.zeros((len(ts), 1, 2)), np.cumsum(steps, axis=1)), axis=1)
    values = Scene([]).clearance(arm, qs)[:, None]  # (T, 1)
    if len(scene):
        c0 = np.array([o.center for o in scene.obstacles])
        vel = np.array([o.velocity for o in scene.obstacles])
        radius = np.array([o.radius for o in scene.obstacles])
        speed = np.hypot(vel[:, 0], vel[:, 1])
        c = c0[None] + vel[None] * ts[:, None, None]  # (T, M, 2)
        dist = np.full(c.shape[:2], np.inf)
        for i, r_link in enumerate(np.asarray(arm.link_radii).tolist()):
            a, b = joints[:, i, None], joints[:, i + 1, None]  # (T, 1, 2)
            ab = b - a
            lam = np.clip(np.sum((c - a) * ab, -1) / np.maximum(np.sum(ab * ab, -1), 1e-300),
                          0.0, 1.0)  # fmt: skip
            foot = a + lam[..., None] * ab
            dist = np.minimum(dist, np.hypot(*np.moveaxis(c - foot, -1, 0)) - r_link)
        grow = np.minimum(factor_v * speed[None] * ts[:, None], accel * ts[:, None] ** 2 / 2)
        values = np.concatenate((values, dist - radius[None] - (eps + grow)), axis=1)
    per = np.where(np.isnan(values), -np.inf, values).min(axis=1)
    k = int(np.argmin(per))
    return float(per[k]), float(ts[k])
