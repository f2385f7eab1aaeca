"""The paper's workspace frame and obstacle reduction (see :mod:`bezier.planner` for the method).

:func:`frame` gives the unit vectors u (along A -> B) and v (toward the base); the reduction keeps
the obstacles the straight joint-space path collides with, ordered along u.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from elastic.errors import InputError
from elastic.geometry.arm import PlanarArm
from elastic.geometry.clearance import ClearanceKernel
from elastic.geometry.scene import Scene
from elastic.planners.certify import bubble_bound, certify_path
from elastic.validate import as_config, as_float_array

MAX_PAPER_OBSTACLES = 4
_REDUCE_STEP = 0.25  # length units the arm moves between samples of the straight path


def frame(a: ArrayLike, b: ArrayLike) -> tuple[NDArray, NDArray]:
    """The paper's unit vectors ``(u, v)``, each ``(2,)``, for end-effector positions A and B.

    ``u = (B - A) / |B - A|``; v is u rotated by +90 degrees, flipped so ``v . A <= 0`` (v points
    to the origin's side of the line AB; see the module docstring for why ``v . AO <= 0`` means
    this). When the line passes through the origin the +90 degree rotation is kept.

    Raises:
        InputError: A and B coincide (u is undefined).
    """
    pa = as_float_array(a, "A", (2,))
    pb = as_float_array(b, "B", (2,))
    d = pb - pa
    norm = float(np.hypot(*d))
    if norm < 1e-12 * max(1.0, float(np.abs(pa).max())):
        raise InputError(f"A and B coincide ({pa.tolist()}); the direction u is undefined")
    u = d / norm
    v = np.array([-u[1], u[0]])
    if float(v @ pa) > 1e-12 * max(1.0, float(np.hypot(*pa))):
        v = -v
    return u, v


def straight_path(arm: PlanarArm, start: NDArray, goal: NDArray) -> NDArray:
    """``(S, n)`` samples of the straight joint path start -> goal (arm moves <= _REDUCE_STEP)."""
    dq = goal - start
    count = int(np.clip(np.ceil(float(bubble_bound(arm, dq)) / _REDUCE_STEP), 1, 2000)) + 1
    return start + np.linspace(0.0, 1.0, count)[:, None] * dq


def reduce_obstacles(
    arm: PlanarArm,
    scene: Scene,
    start: ArrayLike,
    goal: ArrayLike,
    u: ArrayLike,
    *,
    limit: int | None = MAX_PAPER_OBSTACLES,
    margin: float = 0.0,
) -> tuple[int, ...]:
    """The paper's obstacle reduction: obstacles the straight joint path collides with.

    Args:
        arm, scene: the robot and the obstacles.
        start, goal: configurations ``(2,)`` (rad).
        u: ``(2,)`` the unit vector from A to B; the result is ordered by ``center . u``.
        limit: keep at most this many, the deepest penetrations (None keeps all).
        margin: an obstacle closer than this (length units) counts as colliding.

    Returns:
        Indices into ``scene.obstacles``, ordered along u.
    """
    q0 = as_config(start, arm.n, "start")
    q1 = as_config(goal, arm.n, "goal")
    depth = straight_depth(scene.kernel(arm), scene, q0, q1, margin)
    return reduce_by_depth(scene, depth, u, limit, margin)


def straight_depth(
    obs: ClearanceKernel, scene: Scene, start: NDArray, goal: NDArray, margin: float
) -> NDArray:
    """``(M,)`` each obstacle's clearance along the shortest straight joint path.

    Sampled so the arm moves at most ``_REDUCE_STEP`` between samples; an obstacle whose sampled
    clearance is within half a step of ``margin`` (where sampling could miss a contact) is
    decided by :func:`certify_path` against that obstacle alone, and reported at ``margin`` when
    it cannot be certified.
    """
    if obs.m == 0:
        return np.zeros(0)
    path = straight_path(obs.arm, start, goal)
    depth = obs.per_obstacle(path).min(axis=0)
    for i in np.flatnonzero((depth > margin) & (depth <= margin + _REDUCE_STEP / 2)):
        one = Scene([scene.obstacles[i]])
        if not certify_path(obs.arm, one, path, margin=margin).ok:
            depth[i] = margin
    return depth


def reduce_by_depth(
    scene: Scene, depth: NDArray, u: ArrayLike, limit: int | None, margin: float
) -> tuple[int, ...]:
    hit = np.flatnonzero(depth <= margin)
    if limit is not None and hit.size > limit:
        hit = hit[np.argsort(depth[hit], kind="stable")[:limit]]
    return order_along(scene, tuple(int(i) for i in hit), np.asarray(u, dtype=float))


def order_along(scene: Scene, idx: tuple[int, ...], u: NDArray) -> tuple[int, ...]:
    proj = [float(anchor(scene, i)[0] @ u) for i in idx]
    return tuple(idx[j] for j in np.argsort(proj, kind="stable"))


def anchor(scene: Scene, i: int, inner: float = 0.0) -> tuple[NDArray, float]:
    """Centre and radius a control point is placed relative to (-1: the base's inner disc)."""
    if i < 0:
        return np.zeros(2), inner
    o = scene.obstacles[i]
    return np.asarray(o.center, dtype=float), float(o.radius)
