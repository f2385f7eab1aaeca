"""Seeded scenes and strips for the tick benchmark: circles drifting near the paper arm's path.

The arm is the paper's (:data:`bezier.paper.ARM`, links 10 and 7) moving from
:data:`~bezier.paper.PARK` to :data:`~bezier.paper.GOAL`. Each obstacle is a circle placed, by
rejection sampling, at a *slack* in ``[gap_low, gap_high]`` (length units) from the straight
joint-space path PARK -> GOAL: the slack is ``min_f (d(f) - speed t(f))`` over the path
configurations ``q(f) = PARK + f (GOAL - PARK)``, with ``d(f)`` the circle's clearance to the arm
at ``q(f)`` and ``t(f) = stretch f |GOAL - PARK|_inf / max_joint_speed`` the time at which the
strip reaches ``q(f)``, stretched by ``stretch`` (a deformed strip is longer, so its time stamps
are later). So the path is free at t = 0, stays free of the obstacles predicted at the nodes' time
stamps (``c + v t_j``, what the strip checks; the goal's too) with room to spare, and the
obstacles sit inside the strip's influence distance near the start of the path (forces active).
Each circle then orbits its placed position on a small circle (radius ``amplitude``, constant
``speed``, random phase and sense), so it keeps drifting near the arm for any run length with a
smoothly turning velocity (:class:`DriftingCircles`); the scene reports that velocity, which the
strip's constant-velocity prediction uses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from bezier.paper import ARM, GOAL, PARK
from elastic.errors import InputError
from elastic.geometry.primitives import point_segment
from elastic.geometry.scene import Circle, Scene
from elastic.planners.trajectory import Trajectory


@dataclass(frozen=True)
class DriftingCircles:
    """``M`` circles each orbiting its own centre at constant speed.

    ``c(t) = c0 + A (cos phi(t), sin phi(t))``, ``phi(t) = phi0 + sigma speed t / A`` (sigma = +-1,
    the orbit's sense): the velocity ``speed (-sin phi, cos phi) sigma`` turns smoothly, so the
    constant-velocity prediction ``c + v t`` drifts smoothly too and stays within
    ``A + speed t`` of ``c0``.

    Attributes:
        centers: ``(M, 2)`` orbit centres ``c0``.
        radii: ``(M,)`` circle radii.
        phases: ``(M,)`` ``phi0`` (rad).
        senses: ``(M,)`` +1 (counter-clockwise) or -1.
        amplitude: the orbit radius ``A`` (length units).
        speed: length units / s.
    """

    centers: NDArray
    radii: NDArray
    phases: NDArray
    senses: NDArray
    amplitude: float
    speed: float

    def state(self, t: float) -> tuple[NDArray, NDArray]:
        """``(centres (M, 2), velocities (M, 2))`` at time ``t`` (s)."""
        phi = self.phases + self.senses * (self.speed / self.amplitude) * t
        cos, sin = np.cos(phi), np.sin(phi)
        centers = self.centers + self.amplitude * np.stack((cos, sin), axis=-1)
        vel = (self.senses * self.speed)[:, None] * np.stack((-sin, cos), axis=-1)
        return centers, vel

    def scene(self, t: float) -> Scene:
        """The :class:`Scene` at time ``t`` (s)."""
        centers, vel = self.state(t)
        return Scene(
            Circle(c, float(r), v) for c, r, v in zip(centers, self.radii, vel, strict=True)
        )


def path_configs(samples: int = 200) -> NDArray:
    """``(samples, 2)`` configurations on the straight joint-space line PARK -> GOAL."""
    f = np.linspace(0.0, 1.0, samples)[:, None]
    return PARK + f * (GOAL - PARK)


def drifting_circles(
    count: int,
    seed: int,
    *,
    speed: float = 1.5,
    amplitude: float = 0.5,
    radius: tuple[float, float] = (0.4, 0.8),
    gap_low: float = 1.2,
    gap_high: float = 2.5,
    max_joint_speed: float = 1.0,
    stretch: float = 3.0,
    max_tries: int = 200_000,
) -> DriftingCircles:
    """``count`` seeded circles at slack ``[gap_low, gap_high]`` from the path PARK -> GOAL.

    The slack (module docstring) uses ``speed``, ``max_joint_speed`` (rad/s) and ``stretch``; with
    ``gap_low > amplitude`` the path stays free while the circles move. Deterministic in
    ``(count, seed)``.

    Raises:
        InputError: bad arguments, or not enough positions found in ``max_tries`` samples.
    """
    if count < 0:
        raise InputError(f"count must be >= 0, got {count!r}")
    if not 0 <= gap_low < gap_high:
        raise InputError(f"need 0 <= gap_low < gap_high, got {gap_low!r}, {gap_high!r}")
    rng = np.random.default_rng([int(seed), int(count)])
    q = path_configs()
    joints = ARM.fk(q)  # (S, 3, 2)
    length = float(np.max(np.abs(GOAL - PARK)))
    t = np.linspace(0.0, 1.0, len(q)) * stretch * length / max_joint_speed
    lo = joints.reshape(-1, 2).min(axis=0) - gap_high - radius[1]
    hi = joints.reshape(-1, 2).max(axis=0) + gap_high + radius[1]
    centers: list[NDArray] = []
    radii: list[float] = []
    tried = 0
    batch = 512
    while len(centers) < count:
        if tried >= max_tries:
            raise InputError(
                f"found only {len(centers)} of {count} circle positions in {max_tries} samples; "
                f"widen [gap_low, gap_high] = [{gap_low}, {gap_high}]"
            )
        c = rng.uniform(lo, hi, size=(batch, 2))
        r = rng.uniform(*radius, size=batch)
        tried += batch
        # Clearance of each candidate to the whole straight path (one circle per candidate).
        slack = _path_gap(joints, c, r, speed * t)
        for k in np.flatnonzero((slack >= gap_low) & (slack <= gap_high)):
            if len(centers) < count:
                centers.append(c[k])
                radii.append(float(r[k]))
    return DriftingCircles(
        centers=np.array(centers).reshape(-1, 2),
        radii=np.array(radii),
        phases=rng.uniform(0.0, 2 * math.pi, size=count),
        senses=rng.choice([-1.0, 1.0], size=count),
        amplitude=float(amplitude),
        speed=float(speed),
    )


def _path_gap(joints: NDArray, centers: NDArray, radii: NDArray, allowance: NDArray) -> NDArray:
    """``(K,)``: ``min_f (d_k(f) - allowance(f))``, ``d_k(f)`` circle k's clearance at config f.

    ``joints`` ``(S, n+1, 2)`` the arm's joints along the path, ``allowance`` ``(S,)``.
    """
    a = joints[:, :-1][:, :, None, :]  # (S, n, 1, 2)
    b = joints[:, 1:][:, :, None, :]
    d = point_segment(centers, a, b)[0].min(axis=1)  # (S, n, K) -> (S, K)
    return (d - allowance[:, None]).min(axis=0) - radii


def straight_strip(start: NDArray, goal: NDArray, nodes: int) -> Trajectory:
    """The straight line ``start -> goal`` resampled to exactly ``nodes`` rows (>= 2).

    ``Trajectory.resample(L / (nodes - 1))`` with ``L`` the max-norm length splits the one segment
    into ``nodes - 1`` equal parts.
    """
    if nodes < 2:
        raise InputError(f"nodes must be >= 2, got {nodes!r}")
    length = float(np.max(np.abs(goal - start)))
    traj = Trajectory(np.vstack((start, goal)))
    if length == 0.0:
        return traj
    return traj.resample(length / (nodes - 1))


def resample_to(traj: Trajectory, nodes: int) -> Trajectory:
    """``traj`` resampled with the largest step giving at most ``nodes`` rows (keeps every row).

    The rows of ``traj`` are kept, so the piecewise-linear path (and its certificate) is the same;
    the row count is ``nodes`` up to one extra row per original segment, and never below
    ``len(traj)``.
    """
    seg = np.max(np.abs(np.diff(traj.configs, axis=0)), axis=1)
    total = float(seg.sum())
    if len(traj) >= nodes or total == 0.0:
        return traj

    def rows(step: float) -> int:
        return int(np.maximum(1, np.ceil(seg / step - 1e-12)).sum()) + 1

    lo, hi = total / (nodes - 1) / 4.0, total  # rows(lo) > nodes >= rows(hi)
    while rows(lo) <= nodes:
        lo *= 0.5
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        if rows(mid) > nodes:
            lo = mid
        else:
            hi = mid
    return traj.resample(hi)


class FixedPlanner:
    """``.plan(start, goal, scene)``: the straight line resampled to ``nodes`` rows (no checks).

    The replanner's initial plan in the benchmark: the scenes keep that line free (a test
    double of a planner, not one: it checks nothing).
    """

    def __init__(self, nodes: int) -> None:
        self.nodes = int(nodes)

    def plan(self, start: NDArray, goal: NDArray, scene: Scene) -> Trajectory:
        return straight_strip(np.asarray(start, float), np.asarray(goal, float), self.nodes)


class ResampledPlanner:
    """Wraps a planner so its trajectories have about ``nodes`` rows (:func:`resample_to`)."""

    def __init__(self, inner: object, nodes: int) -> None:
        self.inner = inner
        self.nodes = int(nodes)

    def plan(self, start: NDArray, goal: NDArray, scene: Scene) -> Trajectory:
        return resample_to(self.inner.plan(start, goal, scene), self.nodes)  # type: ignore[attr-defined]
