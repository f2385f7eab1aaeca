"""The lookahead's cheap candidate continuations, built in the tick (pure functions).

Every candidate is a :class:`~elastic.spacetime.timed.TimedMotion` with times from the scene's
snapshot: row 0 is ``q_now = q0`` at 0, and its configuration at ``dt`` is the command. The
candidates of a *proposed* step ``q0 -> q1`` (the strip's, the goal's or the evasion's, from
:func:`elastic.control.motion.choose_motion`) are ``(0, q0), (dt, q1)`` followed by a tail from
``q1`` over ``[dt, end]``:

- :func:`hold_tail`: holding ``q1`` (rows every ``row_dt``);
- :func:`path_tail`: the strip's remaining path from ``q1`` at the speed limit ``v``, each
  straight piece of its nodes taking ``|Δq|_inf / v`` s, cut at ``end`` or held after its last
  node;
- the previous continuation re-timed (:meth:`TimedMotion.retime_from`): its rest from the
  command's time on, joined from ``q1`` at the speed limit.

Besides, from ``q0`` itself: :func:`escape` moves at the speed limit along a direction for a
while, then holds. Joint limits: every end is projected onto the limits' box, so a motion that
starts inside it stays inside (the box is convex). The motions are built unchecked
(:meth:`TimedMotion.trusted`, every tick): their times increase by construction.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from elastic.geometry.arm import PlanarArm
from elastic.spacetime.timed import TimedMotion

_EPS = 1e-9  # s: rows closer than this are merged


def prefixed(q0: NDArray, dt: float, tail: TimedMotion) -> TimedMotion:
    """``(0, q0)``, then ``tail`` (which starts at the command ``q1``) delayed by ``dt`` s."""
    return TimedMotion.trusted(
        np.concatenate(([0.0], dt + tail.times)), np.vstack((q0[None], tail.configs))
    )


def starting_at(motion: TimedMotion, q0: NDArray) -> TimedMotion:
    """``motion`` with its first row exactly ``q0``: a re-timed motion that the arm is on
    starts where it interpolates (:meth:`TimedMotion.retime_from` joins only a gap of more than
    a nanosecond at the speed limit), which may differ from ``q0`` in the last bits."""
    if np.array_equal(motion.start, q0):
        return motion
    configs = motion.configs.copy()
    configs[0] = q0
    return TimedMotion.trusted(motion.times, configs)


def until(motion: TimedMotion, end: float, row_dt: float) -> TimedMotion:
    """``motion`` over ``[0, end]`` (s): cut at ``end`` (its configuration then as the last
    row), or held after its end with rows every ``row_dt`` s (the last at or just past
    ``end``: :meth:`TimedMotion.extended`)."""
    if motion.duration > end + _EPS:
        keep = motion.times < end - _EPS
        return TimedMotion.trusted(
            np.append(motion.times[keep], end), np.vstack((motion.configs[keep], motion.at(end)))
        )
    return motion.extended(end, row_dt)


def hold_tail(q1: NDArray, duration: float, row_dt: float) -> TimedMotion:
    """Holding ``q1`` for ``duration`` s (rows every ``row_dt``, the last at or past it)."""
    steps = max(1, math.ceil(duration / row_dt - 1e-9))
    return TimedMotion.trusted(np.arange(steps + 1) * row_dt, np.repeat(q1[None], steps + 1, 0))


def path_tail(
    q1: NDArray, path: NDArray, speed: float, duration: float, row_dt: float
) -> TimedMotion:
    """From ``q1`` through the nodes of ``path (N, n)`` at the speed limit ``speed`` (rad/s),
    over ``duration`` s (cut, or held at the path's end)."""
    pts = np.vstack((q1[None], path))
    seg = np.abs(np.diff(pts, axis=0)).max(axis=1) / speed
    moving = seg > _EPS
    times = np.concatenate(([0.0], np.cumsum(seg[moving])))
    configs = np.vstack((q1[None], pts[1:][moving]))
    return until(TimedMotion.trusted(times, configs), duration, row_dt)


def remaining_path(path: NDArray, q0: NDArray, q1: NDArray) -> NDArray:
    """``(M, n)``: the nodes of ``path (N, n)`` (``path[0]`` at ``q0``) after the last one
    within ``|q1 - q0|_inf`` of ``q0`` (max norm): the path still ahead of the command ``q1``
    of :func:`elastic.control.motion.follow_step`."""
    step = float(np.max(np.abs(q1 - q0))) + _EPS
    inside = np.abs(path - q0).max(axis=1) <= step
    last = len(path) - 1 - int(inside[::-1].argmax())
    return path[last + 1 :]


def escape(
    arm: PlanarArm,
    q0: NDArray,
    direction: NDArray,
    speed: float,
    move: float,
    end: float,
    row_dt: float,
) -> TimedMotion:
    """From ``q0`` along ``direction (n,)`` (max-norm 1) at ``speed`` rad/s for ``move`` s (the
    end projected onto the joint limits), then holding until ``end`` s."""
    target = q0 + speed * move * direction
    if arm.has_limits:
        target = np.clip(target, arm.lower, arm.upper)
    return until(TimedMotion.trusted(np.array([0.0, move]), np.stack((q0, target))), end, row_dt)


def escapes(
    arm: PlanarArm,
    q0: NDArray,
    directions: NDArray,
    speed: float,
    move: float,
    end: float,
    row_dt: float,
) -> list[TimedMotion]:
    """:func:`escape` along each of ``directions (D, n)``, built at once: the same motions, the
    held rows' times shared (read-only)."""
    if not (end > move + 1e-9 and move > 0 and row_dt > 0 and math.isfinite(end)):  # cut, or
        # no rows added by TimedMotion.extended, or its error: one at a time
        return [escape(arm, q0, d, speed, move, end, row_dt) for d in directions]
    targets = q0 + speed * move * directions
    if arm.has_limits:
        targets = np.clip(targets, arm.lower, arm.upper)
    count = math.ceil((end - move) / row_dt - 1e-9)  # TimedMotion.extended's rows
    times = np.concatenate(([0.0, move], move + row_dt * np.arange(1, count + 1)))
    times.setflags(write=False)
    out = []
    for target in targets:
        configs = np.empty((count + 2, len(q0)))
        configs[0], configs[1:] = q0, target
        out.append(TimedMotion.trusted(times, configs))
    return out


def escape_directions(repulsion: NDArray, directions: NDArray, count: int) -> NDArray:
    """``(<= count, n)``: the repulsive direction (scaled to max-norm 1, when not zero) and the
    evasion's joint directions ``(D, n)``, most aligned with the repulsion first (stable)."""
    g = np.asarray(repulsion, dtype=float)
    gmax = float(np.max(np.abs(g))) if g.size else 0.0
    rows = directions
    if gmax > 1e-12:
        g = g / gmax
        order = np.argsort(-(directions @ g), kind="stable")
        rows = np.vstack((g[None], directions[order]))
    return rows[:count]
