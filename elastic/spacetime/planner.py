"""The space-time planner: a certified continuation from a state, waiting where it must.

For arms of at most three joints :class:`SpaceTimePlanner` runs the reachability sweep of
:mod:`elastic.spacetime.sweep` over the horizon and extracts from it

- the earliest arrival at the goal that then holds the goal until the horizon's end, or else
- the motion to the cell of ``R(K)`` (reachable at the horizon's end, so safe to hold until
  then) closest to the goal (joint-space Euclidean distance, then the lowest cell index).

Backtracking follows each cell's parent move, staying preferred, so the motion reaches every
cell of it as early as the sweep can and waits there. The extracted motion is then checked
densely (:func:`elastic.spacetime.check.certify_continuation`); a motion that fails is never
returned. For more than three joints the sweep's window is too large; the planner then tries
only two candidates (documented fallback until a sampling planner, e.g. ST-RRT*, is added): the
straight joint-space line to the goal at the speed limit, then holding there, and holding the
start; the first one certified is returned.

Unlimited joints reach the goal's nearest image, ``start + wrap(goal - start)``
(:func:`elastic.geometry.angles.joint_motion`): a motion's joint values are real numbers.
"""

from __future__ import annotations

import math
import threading
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from elastic import jit
from elastic.errors import InputError
from elastic.geometry.angles import joint_motion
from elastic.geometry.arm import PlanarArm
from elastic.geometry.obstacles import Circle, Polygon
from elastic.geometry.scene import Scene
from elastic.spacetime.check import ContinuationCheck, ContinuationChecker, certify_continuation
from elastic.spacetime.margin import Margin
from elastic.spacetime.sweep import START, STAY, SweepProblem, run_sweep, sweep_problem
from elastic.spacetime.timed import TimedMotion
from elastic.validate import check_resolution_deg, planner_endpoints

MAX_SWEEP_JOINTS = 3
"""Arms with more joints take the fallback candidates (module docstring)."""


class SweepResult(NamedTuple):
    """What :meth:`SpaceTimePlanner.search` found.

    Attributes:
        motion: the certified continuation, or None.
        reached_goal: the motion ends at the goal (else at the closest holdable configuration).
        arrival_time: s, when the motion reaches its last configuration (``inf`` without one).
        reason: ``"goal"``, ``"closest"``, ``"hold"``, or why there is no motion.
        check: the dense check of the extracted motion (None when nothing was extracted).
        cells_measured: lattice cells whose clearance the sweep computed.
    """

    motion: TimedMotion | None
    reached_goal: bool
    arrival_time: float
    reason: str
    check: ContinuationCheck | None
    cells_measured: int


def _none(reason: str, check: ContinuationCheck | None = None, cells: int = 0) -> SweepResult:
    return SweepResult(None, False, math.inf, reason, check, cells)


class SpaceTimePlanner:
    """Certified continuations over a horizon by the (q, t) reachability sweep.

    Args:
        arm: the robot.
        max_joint_speed: v, rad/s (> 0): ``|q(t + dt) - q(t)|_inf <= v dt``, as the Replanner's.
        resolution_deg: h, the lattice's cell size (degrees, in ``RESOLUTION_DEG_RANGE``).
        horizon: H, s (> 0): the continuation covers ``[0, K Δt]``, ``K = ceil(H / Δt)``.
        dt: Δt, s (> 0), the sweep's time step; default ``h / v`` (one cell per step). Otherwise
            ``s = floor(v Δt / h)`` cells per step (>= 1, and ``(2 s + 1)^n <= 127`` moves).
        max_depth: bisection depth of the final dense check.

    Raises:
        InputError: a value out of range.
    """

    def __init__(
        self,
        arm: PlanarArm,
        max_joint_speed: float,
        resolution_deg: float = 2.0,
        horizon: float = 1.5,
        dt: float | None = None,
        max_depth: int = 10,
    ) -> None:
        if not isinstance(arm, PlanarArm):
            raise InputError(f"arm must be a PlanarArm, got {type(arm).__name__}")
        self.arm = arm
        self.max_joint_speed = _positive(max_joint_speed, "max_joint_speed")
        self.h = math.radians(check_resolution_deg(resolution_deg))
        self.horizon = _positive(horizon, "horizon")
        v = self.max_joint_speed
        if dt is None:
            self.s, self.dt = 1, self.h / v
        else:
            self.dt = _positive(dt, "dt")
            self.s = math.floor(v * self.dt / self.h + 1e-9)
            if self.s < 1:
                raise InputError(
                    f"dt = {dt!r} s moves less than one cell ({resolution_deg} deg) at "
                    f"{v:g} rad/s; use dt >= {self.h / v:.6g} s"
                )
        if arm.n <= MAX_SWEEP_JOINTS and (2 * self.s + 1) ** arm.n > 127:
            raise InputError(f"{self.s} cells per step gives more than 127 moves; shorten dt")
        self.steps = max(1, math.ceil(self.horizon / self.dt - 1e-9))
        self.max_depth = int(max_depth)

    def plan(
        self, start: ArrayLike, goal: ArrayLike, scene: Scene, margin: Margin | None = None
    ) -> TimedMotion | None:
        """The certified continuation of :meth:`search`, or None when there is none."""
        return self.search(start, goal, scene, margin).motion

    def search(
        self, start: ArrayLike, goal: ArrayLike, scene: Scene, margin: Margin | None = None
    ) -> SweepResult:
        """A certified continuation from ``start (n,)`` toward ``goal (n,)`` (rad) among the
        obstacles of ``scene`` predicted and inflated by ``margin`` (default :class:`Margin`);
        times from the scene's snapshot.

        Raises:
            InputError: malformed input, or a start or goal outside the joint limits.
        """
        arm = self.arm
        if not isinstance(scene, Scene):
            raise InputError(f"scene must be a Scene, got {type(scene).__name__}")
        margin = Margin() if margin is None else margin
        if not isinstance(margin, Margin):
            raise InputError(f"margin must be a Margin, got {type(margin).__name__}")
        q0, q1 = planner_endpoints(start, goal, arm.n)
        arm.check_within_limits(q0, "start")
        arm.check_within_limits(q1, "goal")
        target = q0 + joint_motion(q0, q1, arm.limited)
        if arm.n > MAX_SWEEP_JOINTS:
            return self._fallback(scene, q0, target, margin)
        problem = sweep_problem(arm, scene, q0, target, margin, self.h, self.s, self.dt,
                                self.steps, self.max_joint_speed * self.dt)  # fmt: skip
        parent, goal_parent, cells = run_sweep(arm, scene, problem, margin)
        if parent[0].max() < 0:
            return _none("the start is not clear of the inflated prediction", cells=cells)
        extracted = _extract(problem, parent, goal_parent)
        if extracted is None:
            return _none("no continuation stays clear until the horizon", cells=cells)
        motion, reached, arrival = extracted
        check = certify_continuation(arm, scene, motion, margin, max_depth=self.max_depth)
        if not check.ok:
            reason = f"the extracted motion failed the dense check at {check.first_bad_time:.4g} s"
            return _none(reason, check, cells)
        return SweepResult(motion, reached, arrival, "goal" if reached else "closest", check,
                           cells)  # fmt: skip

    def _fallback(
        self, scene: Scene, start: NDArray, target: NDArray, margin: Margin
    ) -> SweepResult:
        """More than three joints: the straight line to the goal then holding it, else holding
        the start (module docstring)."""
        v, dt, end = self.max_joint_speed, self.dt, self.steps * self.dt
        travel = float(np.max(np.abs(target - start)))
        duration = travel / v
        rows = max(1, math.ceil(duration / dt - 1e-9))
        times = np.append(np.arange(rows) * dt, duration) if travel > 0 else np.zeros(1)
        frac = np.clip(times / duration, 0.0, 1.0) if travel > 0 else np.zeros(1)
        line = TimedMotion(times, start + frac[:, None] * (target - start)).extended(end, dt)
        check = certify_continuation(self.arm, scene, line, margin, max_depth=self.max_depth)
        if check.ok:
            return SweepResult(line, True, duration, "goal", check, 0)
        hold = TimedMotion.hold(start, end, dt)
        check = certify_continuation(self.arm, scene, hold, margin, max_depth=self.max_depth)
        if check.ok:
            return SweepResult(hold, False, 0.0, "hold", check, 0)
        return _none("neither the straight line nor holding is certified", check)


def _positive(value: Any, name: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name} must be a number, got {value!r}") from exc
    if not (math.isfinite(v) and v > 0):
        raise InputError(f"{name} must be finite and > 0, got {value!r}")
    return v


def _backtrack(p: SweepProblem, parent: NDArray, flat: int, step: int) -> list[NDArray]:
    """The cells ``(n,)`` of steps ``0 .. step`` on the way to window cell ``flat`` at ``step``."""
    cell = p.coords(np.array(flat))
    path = [cell]
    for k in range(step, 0, -1):
        code = int(parent[k, p.flat(cell)])
        if code < 0:
            raise AssertionError("a reached cell without a parent")  # internal invariant
        cell = cell - p.offsets[code]
        path.append(cell)
    return path[::-1]


def _extract(
    p: SweepProblem, parent: NDArray, goal_parent: NDArray
) -> tuple[TimedMotion, bool, float] | None:
    """``(motion, reached the goal, arrival time)`` from a sweep's parents (module docstring)."""
    steps = p.steps
    if goal_parent[steps] != -1:
        k = steps
        while goal_parent[k] == STAY:
            k -= 1
        if goal_parent[k] == START:
            rows = [p.goal] * (steps + 1)
        else:
            cells = _backtrack(p, parent, int(goal_parent[k]), k - 1)
            rows = [p.configs(c) for c in cells] + [p.goal] * (steps + 1 - k)
        return TimedMotion(p.times, np.array(rows)), True, float(p.times[k])
    end = np.flatnonzero(parent[steps] >= 0)
    if not len(end):
        return None
    q_end = p.configs(p.coords(end))
    dist = np.sqrt(np.sum((q_end - p.goal) ** 2, axis=1))
    best = int(end[np.lexsort((end, dist))[0]])
    cells = _backtrack(p, parent, best, steps)
    k = steps
    while k > 0 and np.array_equal(cells[k - 1], cells[steps]):
        k -= 1
    configs = np.array([p.configs(c) for c in cells])
    return TimedMotion(p.times, configs), False, float(p.times[k])


_WARM = threading.Event()


def warm_up() -> None:
    """Compile (or load from numba's disk cache) the check's and the sweep's kernels now, once per
    process, at the specialisations the planner and the check call. A no-op on the numpy path."""
    if _WARM.is_set() or not jit.compiled():
        return
    _WARM.set()
    arm = PlanarArm((10.0, 7.0))
    scene = Scene([Circle((-8.0, 8.0), 1.0), Polygon([(5, 5), (7, 5), (7, 7)], (0.5, 0.0))])
    planner = SpaceTimePlanner(arm, 1.0, resolution_deg=10.0, horizon=0.5)
    planner.search((0.0, 0.0), (0.2, 0.1), scene)
    ContinuationChecker(arm, scene).verdict(TimedMotion.hold((0.0, 0.0), 0.2, 0.1))  # the tick's


jit.register_warm_up(warm_up)
