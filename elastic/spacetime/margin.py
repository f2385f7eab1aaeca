"""The prediction margin δ(τ) and the inflated prediction the space-time checks test against.

A continuation is checked against the obstacles as predicted (:meth:`elastic.Scene.predict`),
each grown by a margin that widens with the look-ahead time τ (s, from the scene's snapshot):

    δ_j(τ) = ε + min(f v_j τ, a τ² / 2)     (an obstacle without a known path)
    δ_j(τ) = ε                               (an obstacle with a known ``path``)

with v_j the obstacle's speed bound (:attr:`elastic.Scene.speeds`, length units / s). Under
constant-velocity prediction a disc whose acceleration is at most a is off by at most a τ²/2
after τ seconds; a bounce changes the velocity at once and the error can reach 2 v τ, hence
f = 2 (the lookahead design, LOOKAHEAD.md, "The margin"; Fraichard & Asama, "Inevitable
collision states", Advanced Robotics 18(10), 2004, on why a look-ahead needs one).

**Clearance threshold, not inflated shapes.** A link capsule is clear of obstacle j grown by δ
(its Minkowski sum with a disc of radius δ) exactly when its distance to obstacle j exceeds δ,
for a disc and a convex polygon alike; clear, its distance to the grown obstacle is that
distance less δ. So "clear of the inflated prediction" is tested exactly as

    m_j(q, τ) = d_j(q, τ) - δ_j(τ) > 0  for every obstacle j,

``d_j(q, τ)`` the arm's signed clearance to obstacle j predicted τ later. :func:`column_margins`
returns these per-obstacle margins (plus the arm's own column: the self-distance, -inf outside
the joint limits, never inflated); the check and the sweep use nothing else. :func:`inflated_scene`
builds an actual :class:`~elastic.Scene` (discs grown, polygons' edges pushed out by δ, a
superset of the rounded Minkowski sum) for drawing and reports; its clearance is <= the margin.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from elastic.errors import InputError
from elastic.geometry.arm import PlanarArm
from elastic.geometry.obstacles import Circle, Polygon
from elastic.geometry.scene import Scene
from elastic.geometry.self_collision import self_clearance


@dataclass(frozen=True)
class Margin:
    """The prediction margin ``δ(τ) = ε + min(f v τ, a τ²/2)`` (module docstring).

    Attributes:
        epsilon: ε, length units (>= 0): the margin at τ = 0 and for obstacles with a known path.
        accel: a, length units / s² (>= 0; ``math.inf`` for the bounce bound ``f v τ`` alone, 0 to
            trust constant velocity). The default 1.0 is a placeholder until a is measured on the
            campaign's worlds (their obstacles move at constant velocity between bounces).
        factor_v: f (>= 0, dimensionless): the bounce bound's factor, 2 for a full reversal.

    Raises:
        InputError: a value negative, NaN, or infinite where it must be finite.
    """

    epsilon: float = 0.05
    accel: float = 1.0
    factor_v: float = 2.0

    def __post_init__(self) -> None:
        for name in ("epsilon", "accel", "factor_v"):
            value = getattr(self, name)
            try:
                v = float(value)
            except (TypeError, ValueError) as exc:
                raise InputError(f"Margin.{name} must be a number, got {value!r}") from exc
            bad = not v >= 0 or (math.isinf(v) and name != "accel")
            if bad:
                raise InputError(f"Margin.{name} must be finite and >= 0, got {value!r}")
            object.__setattr__(self, name, v)

    def delta(self, speed: ArrayLike, tau: ArrayLike, known_path: ArrayLike = False) -> NDArray:
        """``δ(τ)`` (length units), broadcast over ``speed`` (length units / s), ``tau`` (s,
        from the snapshot; τ <= 0 gives ε) and ``known_path`` (bool: only ε)."""
        eps, fv, ha = self._params(np.asarray(speed, dtype=float), np.asarray(known_path, bool))
        return delta_of(eps, fv, ha, np.asarray(tau, dtype=float))

    def _params(self, speed: NDArray, known: NDArray) -> tuple[NDArray, NDArray, NDArray]:
        """``(ε, f v, a / 2)`` per obstacle, the growth terms 0 for a known path."""
        eps = np.full(np.broadcast_shapes(speed.shape, known.shape), self.epsilon)
        fv = np.where(known, 0.0, self.factor_v * speed)
        ha = np.where(known, 0.0, 0.5 * self.accel)
        return eps, fv, np.broadcast_to(ha, eps.shape).copy()


def delta_of(eps: NDArray, fv: NDArray, ha: NDArray, tau: NDArray) -> NDArray:
    """``eps + min(fv τ, ha τ²)`` for τ > 0, ``eps`` otherwise (broadcast).

    The one formula of δ: the compiled kernels repeat it operation for operation
    (:func:`elastic.spacetime.check_kernels.delta`), so both paths agree to the bit.
    """
    with np.errstate(invalid="ignore"):
        grow = np.minimum(fv * tau, ha * tau * tau)
    return eps + np.where(tau > 0, grow, 0.0)


def has_paths(scene: Scene) -> NDArray:
    """``(M,)`` bool: which obstacles have a known ``path``."""
    return np.array([o.path is not None for o in scene.obstacles], dtype=bool)


def column_params(scene: Scene, margin: Margin) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """``(ε, f v, a / 2, v)``, each ``(M + 1,)``: the margin's terms and the speed bound of every
    column, the obstacles' then the arm's own (all zero: the self-distance is not inflated and
    does not move). Built from lists in one array call: a tick checks several candidates."""
    speeds = scene.speeds.tolist()
    known = [o.path is not None for o in scene.obstacles]
    f, a = margin.factor_v, 0.5 * margin.accel
    table = np.array(
        [
            [margin.epsilon] * len(speeds) + [0.0],
            [0.0 if k else f * v for k, v in zip(known, speeds, strict=True)] + [0.0],
            [0.0 if k else a for k in known] + [0.0],
            [*speeds, 0.0],
        ]
    )
    return table[0], table[1], table[2], table[3]


def column_margins(
    arm: PlanarArm, scene: Scene, q: ArrayLike, tau: ArrayLike, margin: Margin
) -> NDArray:
    """``(..., M + 1)``: the margins ``m_j = d_j(q, τ) - δ_j(τ)`` (length units) of ``q (..., n)``
    at times ``tau`` (s, broadcastable to ``q.shape[:-1]``) to each obstacle, then the arm's own
    column: the self-distance (``+inf`` without self-collision), ``-inf`` outside the joint
    limits. Clear of the inflated prediction means every column > 0 (NaN is not)."""
    q_arr = np.asarray(q, dtype=float)
    if q_arr.ndim == 0 or q_arr.shape[-1] != arm.n or not np.isfinite(q_arr).all():
        raise InputError(f"q must be finite configurations (..., {arm.n}), got {q_arr.shape}")
    t = np.broadcast_to(np.asarray(tau, dtype=float), q_arr.shape[:-1])
    dist = scene.kernel(arm).per_obstacle(q_arr, t)  # (..., M)
    own = self_clearance(arm, q_arr)
    own = np.where(arm.within_limits(q_arr), own, -np.inf)
    eps, fv, ha, _ = column_params(scene, margin)
    cols = np.concatenate((dist, own[..., None]), axis=-1)
    return cols - delta_of(eps, fv, ha, t[..., None])


def offset_polygon(vertices: NDArray, distance: float) -> NDArray:
    """``(V, 2)``: the counter-clockwise convex polygon whose edges are those of ``vertices``
    pushed out by ``distance`` (>= 0). It contains the polygon's Minkowski sum with a disc of that
    radius: each vertex moves to the meeting point of its two offset edges,
    ``v + δ (n_prev + n_next) / (1 + n_prev · n_next)`` for the edges' outward unit normals."""
    e = np.roll(vertices, -1, axis=0) - vertices  # edge i: v_i -> v_{i+1}
    normal = np.stack((e[:, 1], -e[:, 0]), axis=1) / np.hypot(e[:, 0], e[:, 1])[:, None]
    prev = np.roll(normal, 1, axis=0)  # the edge ending at v_i
    dot = np.sum(prev * normal, axis=1)
    return vertices + distance * (prev + normal) / (1.0 + dot)[:, None]


def inflated_scene(scene: Scene, tau: float, margin: Margin) -> Scene:
    """The prediction ``scene.predict(tau)`` with every obstacle grown by ``δ_j(tau)``: discs by
    radius (exact), polygons by :func:`offset_polygon` (a superset; conservative). Velocities and
    the rest of each path are kept. For drawing and reports: the checks use
    :func:`column_margins`, the exact threshold form (module docstring)."""
    predicted = scene.predict(tau)
    grow = margin.delta(scene.speeds, tau, has_paths(scene))
    out: list[Circle | Polygon] = []
    for o, d in zip(predicted.obstacles, np.atleast_1d(grow).tolist(), strict=True):
        if isinstance(o, Circle):
            out.append(Circle.trusted(o.center, o.radius + d, o.velocity, o.path))
        else:
            out.append(Polygon.trusted(offset_polygon(o.vertices, d), o.velocity, o.path))
    return Scene(out)
