"""One tick's motion: the step along the strip and the certified choice among candidate motions.

Pure functions of the arm, the scene, ``q_now = q0``, the tick ``dt`` and the
:class:`~elastic.params.ReplannerParams`; the :class:`~elastic.control.replanner.Replanner`
supplies its
state (the strip, whether it is evading and its last step).

- :func:`follow_step`: the farthest point along a path inside the max-norm ball
  ``|q - q0|_inf <= s`` with ``s = max_joint_speed dt clip(c / slow_distance, min_speed_fraction,
  1)`` and ``c`` the smallest path clearance among the nodes reached.
- :func:`certified_step`: a motion, or a halved step toward it, passing a certificate: "robust"
  (:func:`~elastic.planners.certify.certify_motion`: free for any obstacle motion at speed <=
  v_max) or
  "predicted" (:func:`~elastic.planners.certify.certify_path` over ``[0, dt]``: free if the
  obstacles keep
  their velocities).
- :func:`choose_motion`: the preferred motion when it certifies and the arm is not in danger
  (right after evading, also only when the preferred motion is not itself losing clearance,
  :func:`elastic.control.evasion.losing`); otherwise the evasion's candidates
  (:mod:`elastic.control.evasion`) in
  their order, robust first, then predicted; else hold (certificate "none").
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from elastic.control import evasion
from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Scene
from elastic.params import ReplannerParams
from elastic.planners.certify import bubble_bound, certify_motion, certify_path

CERTIFICATES: tuple[str, ...] = ("robust", "predicted", "none")


def follow_step(
    path: NDArray, clearance: NDArray, q0: NDArray, limit: float, params: ReplannerParams
) -> NDArray:
    """``(n,)`` the farthest point along ``path (N, n)`` (``path[0] == q0``) within ``s`` of ``q0``.

    ``clearance (N,)`` is the path's clearance per node and ``limit = max_joint_speed dt`` (rad);
    ``s`` as in the module docstring. The point is where the path leaves the ball for the last
    time, so wiggles smaller than a step are cut; the path's end if it lies inside.
    """
    dist = np.abs(path - q0).max(axis=1)
    beyond = dist > limit
    last = int(beyond.argmax()) + 1 if beyond.any() else len(path)
    c = float(clearance[:last].min())
    s = limit * min(1.0, max(params.min_speed_fraction, c / params.slow_distance))
    inside = dist <= s  # True at node 0 (path[0] == q0)
    j = len(path) - 1 - int(inside[::-1].argmax())
    if j == len(path) - 1:
        return path[-1].copy()
    a = path[j] - q0  # node j is inside the ball, node j + 1 outside
    b = path[j + 1] - path[j]
    # The segment leaves the ball where the first joint reaches |a_k + lam b_k| = s.
    lam = 1.0
    for ak, bk in zip(a.tolist(), b.tolist(), strict=True):
        if bk > 0.0:
            lam = min(lam, (s - ak) / bk)
        elif bk < 0.0:
            lam = min(lam, (s + ak) / -bk)
    return q0 + np.clip(a + max(lam, 0.0) * b, -s, s)


def certified_step(
    arm: PlanarArm,
    scene: Scene,
    q0: NDArray,
    target: NDArray,
    dt: float,
    rho0: float,
    certificate: str,
    params: ReplannerParams,
    measured: tuple[NDArray, float] | None = None,
) -> NDArray | None:
    """``target`` (clipped to the speed limit) or a halved step toward it passing ``certificate``
    ("robust" or "predicted"), halved at most ``max_halvings`` times; else None.

    ``rho0`` is the clearance at ``q0`` (length units; nan fails every motion). ``measured``:
    the ends' clearances if known (trusted: ``(H,)`` static for "robust", at ``dt`` for
    "predicted", of :func:`halved_ends`; and ``q0``'s at time 0), else measured here.
    """
    qs = halved_ends(q0, target, dt, params)
    kern = scene.kernel(arm)
    m = params.margin
    robust = certificate == "robust"
    when = None if robust else np.full(len(qs), dt)
    got: list[float] = [] if measured is None else measured[0].tolist()

    def end(h: int) -> float:
        """End ``h``'s clearance: the first end alone, then all the others in one call."""
        if h >= len(got):
            part = slice(len(got), None) if got else slice(0, 1)
            got.extend(kern.clearance(qs[part], None if when is None else when[part]).tolist())
        return got[h]

    if robust:
        v_max = scene.max_speed
        for h, q in enumerate(qs):
            if float(bubble_bound(arm, q - q0)) + v_max * dt + m < rho0:
                return q.copy()  # certify_motion's shortcut: no geometry needed
            rho_b = end(h)
            if not (rho0 > m and rho_b > m + v_max * dt):
                continue  # certify_motion's end test fails (nan too)
            if certify_motion(arm, scene, q0, q, dt, margin=m, rho_a=rho0,
                              max_depth=params.motion_depth, rho_b=rho_b):  # fmt: skip
                return q.copy()
        return None
    start = _start(arm, scene, q0) if measured is None else measured[1]
    for h, q in enumerate(qs):
        ahead = end(h)
        if not (start - m > 0 and ahead - m > 0):
            continue  # certify_path's row test fails (nan too)
        rows = np.array([start, ahead])
        if certify_path(arm, scene, np.stack((q0, q)), (0.0, dt), margin=m,
                        clearance=rows).ok:  # fmt: skip
            return q.copy()
    return None


def certificate_of(
    arm: PlanarArm,
    scene: Scene,
    q0: NDArray,
    q: NDArray,
    dt: float,
    rho0: float,
    params: ReplannerParams,
) -> str:
    """The best certificate of the motion ``q0 -> q`` over ``dt`` s as it is (no halving):
    "robust", else "predicted", else "none" (:func:`certified_step`'s tests)."""
    ok = certify_motion(
        arm, scene, q0, q, dt, margin=params.margin, rho_a=rho0, max_depth=params.motion_depth
    )
    if ok:
        return "robust"
    if certify_path(arm, scene, np.stack((q0, q)), (0.0, dt), margin=params.margin).ok:
        return "predicted"
    return "none"


def halved_ends(q0: NDArray, target: NDArray, dt: float, params: ReplannerParams) -> NDArray:
    """``(H, n)``: the ends of :func:`certified_step`'s motions, ``q0 + dq`` with ``dq`` the step
    to ``target`` clipped to the speed limit, then halved (H <= max_halvings + 1; the last one
    zero or the last)."""
    limit = params.max_joint_speed * dt
    steps = [np.clip(target - q0, -limit, limit)]
    while len(steps) <= params.max_halvings and np.any(steps[-1]):
        steps.append(0.5 * steps[-1])
    return q0 + np.array(steps)


def _start(arm: PlanarArm, scene: Scene, q0: NDArray) -> float:
    """The clearance of ``q0`` at time 0 (the predicted certificate's first row)."""
    return float(scene.kernel(arm).clearance(q0[None], np.zeros(1))[0])


def _measure_all(
    arm: PlanarArm,
    scene: Scene,
    q0: NDArray,
    targets: list[NDArray],
    dt: float,
    certificate: str,
    params: ReplannerParams,
) -> list[tuple[NDArray, float]]:
    """:func:`certified_step`'s ``measured`` for each of ``targets``, in one clearance call."""
    ends = [halved_ends(q0, t, dt, params) for t in targets]
    rows = np.concatenate(ends)
    kern = scene.kernel(arm)
    if certificate == "robust":
        clear, start = kern.clearance(rows), math.nan
    else:
        clear, start = kern.clearance(rows, np.full(len(rows), dt)), _start(arm, scene, q0)
    cuts = np.cumsum([len(e) for e in ends])[:-1]
    return [(c, start) for c in np.split(clear, cuts)]


def choose_motion(
    arm: PlanarArm,
    scene: Scene,
    q0: NDArray,
    dt: float,
    rho0: float,
    params: ReplannerParams,
    preferred_q: NDArray,
    preferred: str,
    keep: NDArray | None,
) -> tuple[NDArray, str, str]:
    """Pick a certified motion: ``(q, mode, certificate)`` (module docstring).

    Args:
        rho0: clearance at ``q0`` (length units).
        preferred_q: ``(n,)`` the motion of the ``preferred`` mode ("follow", "goal", or "hold",
            where ``preferred_q`` is ``q0``).
        keep: while evading, the last step ``q - q0`` (it stays a candidate, raises the
            danger threshold, and the preferred motion is taken at once only if it is not
            :func:`~elastic.control.evasion.losing`); None otherwise.

    The mode is the preferred one, "evade" or "hold"; the certificate one of
    :data:`CERTIFICATES`.
    """
    evading = keep is not None
    safe = not evasion.in_danger(arm, scene, q0, dt, rho0, params, evading)
    if safe and evading:
        safe = not evasion.losing(arm, scene, q0, preferred_q, dt, rho0, params)
    if safe:
        q = certified_step(arm, scene, q0, preferred_q, dt, rho0, "robust", params)
        if q is not None:
            return q, preferred, "robust"
    cands, kinds, order = evasion.evasion_order(
        arm, scene, q0, dt, params, preferred_q, preferred, keep
    )
    for certificate in CERTIFICATES[:2]:
        batch: list[tuple[NDArray, float]] = []
        for k, i in enumerate(order):
            if k == 1:  # the first refused: the others' ends measured at once
                batch = _measure_all(arm, scene, q0, [cands[j] for j in order[1:]], dt,
                                     certificate, params)  # fmt: skip
            given = batch[k - 1] if k else None
            q = certified_step(arm, scene, q0, cands[i], dt, rho0, certificate, params, given)
            if q is not None:
                return q, "evade" if kinds[i] == "keep" else kinds[i], certificate
    return q0.copy(), "hold", "none"
