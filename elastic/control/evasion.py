"""The evasion search: which motion to try when obstacles close in on the arm (pure functions).

The :class:`~elastic.control.replanner.Replanner` calls these each tick; they read no replanner
state, only
the arm, the scene, the configuration ``q_now = q0``, the tick ``dt``, the
:class:`~elastic.params.ReplannerParams` and, while evading, the last step taken. With ``rho_0``
the clearance at ``q0``, ``v_max`` the fastest obstacle's speed, ``H = evade_horizon`` and
``c(q, t)`` the clearance against the obstacles predicted ``t`` seconds ahead:

- Danger (:func:`in_danger`): holding still would score ``c_hold = min_t c(q0, t) < threshold``
  and ``c_hold < rho_0`` over ``t = dt, 2 dt, ... <= H``. It is checked only when
  ``rho_0 - v_max H < threshold``, so static obstacles never trigger it (the strip and the
  certificate handle them). The threshold is ``evade_distance``, ``resume_factor`` times larger
  while evading (:func:`threshold`: hysteresis against switching back and forth every tick, which
  halves the escape speed).
- Candidates (:func:`candidates`), targets after ``dt``: the preferred motion (the strip's step,
  the goal step or holding), the repulsive direction ``g = sum_p w_p J_p^T n_p`` at full speed
  (:func:`elastic.strip.forces.evasion_direction`, Khatib 1986's weight), every single and combined
  joint motion at full speed (:func:`directions`), holding still, and while evading the last
  evasion step ("keep", always the last row).
- Scores (:func:`escape_scores`): ``score = min_t c(q0 + v t, t)`` over ``t <= H``, the clearance
  if each candidate kept its joint velocity ``v``; and the escape value over the longer
  ``escape_horizon``: the best of ``min_t c`` when the velocity is kept throughout or the arm
  stops after each of ``escape_stops`` seconds (a fast obstacle takes about a second to pass; over
  ``H`` alone, holding still and the dodge that gets out of its way score alike).
- Leaving evasion (:func:`losing`): right after an evading tick, the preferred motion is taken
  without ranking only if it passes the danger test itself: its score is at least
  ``evade_distance`` or at least ``rho_0``.
- Order (:func:`ranking`): the preferred motion first while its score is at least the threshold;
  otherwise by escape value, and while evading the last evasion step first unless another
  candidate ranks more than ``keep_tolerance`` better.

The replanner then certifies the candidates in this order
(:func:`elastic.planners.certify.certify_motion`).
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numpy.typing import NDArray

from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Scene
from elastic.geometry.self_collision import pair_distances
from elastic.geometry.witnesses import joint_torques
from elastic.params import ReplannerParams
from elastic.strip.forces import evasion_weight

_INFLUENCE_PAD = 1e-9  # length: the repulsion's influence distance is never exactly a clearance


@functools.lru_cache(maxsize=32)
def directions(n: int, max_combined_joints: int) -> NDArray:
    """``(D, n)`` evasion directions at full speed (read-only: built once per arguments).

    Every non-zero vector of ``{-1, 0, 1}^n`` (single and combined joint motions, ``3^n - 1``) for
    ``n <= max_combined_joints``, else the ``2 n`` single-joint motions ``+-e_k``.
    """
    if n <= max_combined_joints:
        grid = np.array(np.meshgrid(*([[-1.0, 0.0, 1.0]] * n), indexing="ij")).reshape(n, -1).T
        out = grid[np.any(grid != 0.0, axis=1)]
    else:
        eye = np.eye(n)
        out = np.concatenate((eye, -eye))
    out.flags.writeable = False
    return out


def threshold(params: ReplannerParams, evading: bool) -> float:
    """Clearance (length units) below which the arm is in danger: ``evade_distance``, times
    ``resume_factor`` while evading."""
    return params.evade_distance * (params.resume_factor if evading else 1.0)


def repulsion(
    arm: PlanarArm, scene: Scene, q0: NDArray, dt: float, params: ReplannerParams
) -> NDArray:
    """``(n,)`` the repulsive direction ``sum_p w_p J_p^T n_p`` against the obstacles at ``+dt``
    (:func:`elastic.strip.forces.evasion_direction`, from the scene's compiled witnesses and
    :func:`elastic.geometry.witnesses.joint_torques`).

    The influence distance is ``evade_distance + v_max evade_horizon``: how close an obstacle may
    come over the horizon (:func:`elastic.strip.forces.evasion_direction`). With ``self_collision``
    the arm's own pairs within ``evade_distance`` add theirs
    (:func:`elastic.geometry.self_collision.self_evasion_direction`).

    Read-only; the last call's answer is kept (the evasion's candidates and the lookahead's
    escapes ask for the same one in a tick).
    """
    key = (float(dt), np.asarray(q0, dtype=float).tobytes())
    last = _LAST_REPULSION
    if last and last[0] is scene and last[1] is arm and last[2] is params and last[3] == key:
        return last[4]
    g = _repulsion(arm, scene, q0, dt, params)
    g.flags.writeable = False
    _LAST_REPULSION[:] = [scene, arm, params, key, g]
    return g


_LAST_REPULSION: list = []  # [scene, arm, params, (dt, q0 bytes), the answer (n,)]


def _repulsion(
    arm: PlanarArm, scene: Scene, q0: NDArray, dt: float, params: ReplannerParams
) -> NDArray:
    """:func:`repulsion`, computed."""
    own = np.zeros(arm.n)
    if arm.self_pairs.size:  # the arm itself, within evade_distance (it does not move toward q0)
        own = self_evasion_direction(arm, q0, params.evade_distance + _INFLUENCE_PAD)
    if len(scene) == 0:
        return own
    d_infl = params.evade_distance + scene.max_speed * params.evade_horizon + _INFLUENCE_PAD
    w = scene.kernel(arm).witnesses(q0[None], np.array([dt]), within=d_infl)
    if not np.any(w.distance < d_infl):
        return own
    return joint_torques(w, evasion_weight(w.distance, d_infl))[0] + own


def _short_times(dt: float, params: ReplannerParams) -> NDArray:
    """``(k,)`` s: ``k = min(ceil(H / dt), max_score_samples)`` samples from ``dt`` to
    ``max(dt, H)``."""
    k = min(max(1, math.ceil(params.evade_horizon / dt - 1e-9)), params.max_score_samples)
    return np.linspace(dt, max(dt, params.evade_horizon), k)


def scores(
    arm: PlanarArm, scene: Scene, q0: NDArray, targets: NDArray, dt: float, params: ReplannerParams
) -> NDArray:
    """``(C,)`` min predicted clearance of each target ``(C, n)`` continued over the horizon.

    ``min_t c(q0 + v t, t)`` with ``v = (target - q0) / dt`` over the samples ``t`` of
    ``[dt, max(dt, evade_horizon)]``; ``inf`` in an empty scene.
    """
    if len(scene) == 0:
        return np.full(len(targets), np.inf)
    t = _short_times(dt, params)
    vel = (targets - q0) / dt  # (C, n)
    q = q0 + vel[:, None, :] * t[:, None]  # (C, K, n)
    return scene.kernel(arm).clearance(q, t).min(axis=1)  # q0, targets: validated, finite


def in_danger(
    arm: PlanarArm,
    scene: Scene,
    q0: NDArray,
    dt: float,
    rho0: float,
    params: ReplannerParams,
    evading: bool,
) -> bool:
    """Obstacles close in on ``q0``: holding still is predicted to fall below :func:`threshold`
    and below ``rho0`` (the clearance at ``q0``) within the horizon."""
    limit = threshold(params, evading)
    v_max = scene.max_speed
    if not (v_max > 0.0 and rho0 - v_max * params.evade_horizon < limit):
        return False
    still = float(scores(arm, scene, q0, q0[None], dt, params)[0])
    return still < limit and still < rho0


def losing(
    arm: PlanarArm,
    scene: Scene,
    q0: NDArray,
    target: NDArray,
    dt: float,
    rho0: float,
    params: ReplannerParams,
) -> bool:
    """The motion toward ``target (n,)``, kept for the horizon, is predicted to fall below
    ``evade_distance`` and below ``rho0`` (its :func:`scores`): the test of :func:`in_danger`
    applied to the moving arm. Right after evading, the replanner takes its preferred motion
    without ranking only when this is False (hysteresis: a strip's step back toward the disc just
    dodged, while holding still is safe, made the arm alternate follow and evade every tick or
    two, losing clearance)."""
    if len(scene) == 0:
        return False
    score = float(scores(arm, scene, q0, target[None], dt, params)[0])
    return score < threshold(params, False) and score < rho0


def escape_scores(
    arm: PlanarArm, scene: Scene, q0: NDArray, targets: NDArray, dt: float, params: ReplannerParams
) -> tuple[NDArray, NDArray]:
    """``(score, escape)``, both ``(C,)``, for the targets ``(C, n)``.

    ``score`` is :func:`scores` (each velocity kept over ``evade_horizon``). ``escape`` ranks the
    candidates over the longer ``escape_horizon``: the best, over keeping the velocity throughout
    or stopping after each of ``escape_stops`` seconds, of the min predicted clearance. Clearances
    above ``resume_factor evade_distance + v_max escape_horizon`` may be reported as that cap (they
    rank alike). ``inf`` in an empty scene.
    """
    c = len(targets)
    if len(scene) == 0:
        inf = np.full(c, np.inf)
        return inf, inf
    t_short = _short_times(dt, params)
    k, h, horizon = len(t_short), max(dt, params.evade_horizon), params.escape_horizon
    t_long = np.linspace(h, horizon, params.escape_samples + 1)[1:] if horizon > h else np.zeros(0)
    t = np.concatenate((t_short, t_long))
    vel = (targets - q0) / dt  # (C, n)
    parts = [q0 + vel[:, None, :] * t[:, None]]  # (C, T, n): keep the velocity
    times = [t]
    stops = [(stop, t > stop) for stop in params.escape_stops if t[0] <= stop < t[-1]]
    for stop, later in stops:  # stopped at q0 + vel stop from then on
        parts.append(np.broadcast_to((q0 + vel * stop)[:, None, :], (c, int(later.sum()), len(q0))))
        times.append(t[later])
    cap = params.resume_factor * params.evade_distance + scene.max_speed * horizon
    kernel = scene.kernel(arm)
    per = kernel.clearance(np.concatenate(parts, axis=1), np.concatenate(times), cap)  # (C, S)
    score = per[:, :k].min(axis=1)
    moving = per[:, : len(t)]
    escape = moving.min(axis=1)
    j = len(t)
    for _, later in stops:
        m = int(later.sum())
        before = moving[:, ~later].min(axis=1)
        escape = np.maximum(escape, np.minimum(before, per[:, j : j + m].min(axis=1)))
        j += m
    return score, escape


def candidates(
    arm: PlanarArm,
    scene: Scene,
    q0: NDArray,
    dt: float,
    params: ReplannerParams,
    preferred_q: NDArray,
    preferred: str,
    keep: NDArray | None = None,
) -> tuple[NDArray, list[str]]:
    """``(C, n)`` candidate targets after ``dt`` and their modes, the preferred one first.

    Args:
        preferred_q: ``(n,)`` the preferred motion's target; ``preferred`` its mode ("follow",
            "goal" or "hold").
        keep: ``(n,)`` the last evasion step ``q - q_now`` while evading, else None; added last
            (mode "keep", clipped to the speed limit) when non-zero.

    Modes: the preferred one, "evade" for the repulsive direction and the joint motions, "hold".
    On an arm with joint limits every target is projected onto the limits' box (per joint), so
    with ``q0`` inside the box the whole motion ``q0 -> target`` is (the box is convex).
    """
    limit = params.max_joint_speed * dt
    rows = [preferred_q]
    kinds = [preferred]
    g = repulsion(arm, scene, q0, dt, params)
    gmax = float(np.max(np.abs(g)))
    if gmax > 1e-12:
        rows.append(q0 + limit * g / gmax)
        kinds.append("evade")
    dirs = directions(arm.n, params.max_combined_joints)
    rows.extend(q0 + limit * dirs)
    kinds.extend(["evade"] * len(dirs))
    if preferred != "hold":
        rows.append(q0.copy())
        kinds.append("hold")
    if keep is not None and np.any(keep):
        rows.append(q0 + np.clip(keep, -limit, limit))
        kinds.append("keep")
    targets = np.array(rows)
    if arm.has_limits:  # projected onto the joint limits' box: no candidate leaves it
        np.clip(targets, arm.lower, arm.upper, out=targets)
    return targets, kinds


def ranking(
    score: NDArray, escape: NDArray, kinds: list[str], limit: float, keep_tolerance: float
) -> list[int]:
    """The order in which to try the candidates (indices into ``kinds``).

    By ``escape`` value (best first, stable); the preferred candidate (row 0) first while its
    ``score`` is at least ``limit``; otherwise a last-row "keep" candidate first unless the best
    ranks more than ``keep_tolerance`` above it (a dodge switched every tick goes nowhere).
    """
    order = [int(i) for i in np.argsort(-escape, kind="stable")]
    if score[0] >= limit:
        order.remove(0)
        order.insert(0, 0)
    elif kinds[-1] == "keep" and escape[-1] >= escape[order[0]] - keep_tolerance:
        last = len(kinds) - 1
        order.remove(last)
        order.insert(0, last)
    return order


def evasion_order(
    arm: PlanarArm,
    scene: Scene,
    q0: NDArray,
    dt: float,
    params: ReplannerParams,
    preferred_q: NDArray,
    preferred: str,
    keep: NDArray | None,
) -> tuple[NDArray, list[str], list[int]]:
    """``(targets (C, n), modes, order)``: :func:`candidates` scored and ranked (module docstring).

    ``keep`` is the last evasion step while evading (None otherwise), which also raises the
    threshold (:func:`threshold`).
    """
    cands, kinds = candidates(arm, scene, q0, dt, params, preferred_q, preferred, keep)
    score, escape = escape_scores(arm, scene, q0, cands, dt, params)
    limit = threshold(params, keep is not None)
    return cands, kinds, ranking(score, escape, kinds, limit, params.keep_tolerance)


def self_evasion_direction(arm: PlanarArm, q: NDArray, d0: float) -> NDArray:
    """``(n,)``: ``sum_pairs w J^T n`` over the self-pairs within ``d0`` of ``q (n,)``, with
    ``w = 1 / max(s, 1e-3) - 1 / d0`` (:func:`elastic.strip.forces.evasion_weight`) and ``J^T n``
    the
    torques ``(p - o_k) x n`` on joints ``i < k <= j`` (module docstring); zero when none is
    within ``d0`` (numpy: one configuration per tick)."""
    out = np.zeros(arm.n)
    if not arm.self_pairs.size:
        return out
    dist, p, p_other = pair_distances(arm, np.asarray(q, dtype=float))  # (P,), (P, 2)
    g = p - p_other
    norm = np.hypot(g[:, 0], g[:, 1])
    w = np.where(norm > 0, evasion_weight(dist, d0), 0.0) / np.where(norm > 0, norm, 1.0)
    joints = arm.fk(q)[:-1]  # (n, 2)
    for (i, j), wp, gp, pp in zip(arm.self_pairs.tolist(), w, g, p, strict=True):
        if wp:
            r = pp - joints[i + 1 : j + 1]
            out[i + 1 : j + 1] += wp * (r[:, 0] * gp[1] - r[:, 1] * gp[0])
    return out
