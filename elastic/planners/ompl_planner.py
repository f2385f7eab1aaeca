"""A global planner backend: OMPL's sampling-based planners (RRT-Connect by default) on the arm's
C-space, behind the framework's planner contract (``.plan(start, goal, scene) -> Trajectory``).

Why it lives in ``elastic`` and not with the benchmarks in ``sim.bench``: it is a planner a user
puts in their own loop (for example as the ``Replanner``'s fallback), not a measuring tool, and it
is the sampling-based choice for arms with more than 3 joints, where a grid over the whole
configuration space grows too large for :class:`~elastic.planners.global_planner.GlobalPlanner`.
The benchmarks
use it as a baseline through this same adapter. OMPL stays optional, so ``import elastic`` needs
numpy and scipy only: ``ompl`` is imported lazily, when a planner is constructed (``pip install
-e ".[ompl]"``; the ``bench`` extra includes it).

A plan must end at the goal as given, not at the goal plus whole turns, so joint values are real
numbers: the state space is OMPL's ``RealVectorStateSpace`` bounded per joint by the span of start
and goal with ``WINDOW_MARGIN`` to spare on each side (the window of
:mod:`elastic.planners.grid_graph`), not the torus (S^1)^n, on which a solution may end a turn
from the goal; a limited joint's bounds are cut to its limits (an interval, never wrapped).

Validity is OMPL's fastest honest check we found for this arm (``python -m sim.bench.ompl``
measures the options): a scalar closed-form clearance in plain Python
(:class:`elastic.planners.ompl_check.ScalarClearance`, forward kinematics and a capsule-circle or
capsule-polygon distance per link and obstacle) as the per-state callback, since a batched numpy
call costs about 15 us whatever its size. A state is valid when its clearance exceeds
:data:`elastic.planners.ompl_check.TIE_MARGIN`. Motions are validated by

- ``motion_check="certified"`` (the default): a Python ``MotionValidator`` certifying each motion
  with the bubble bound ``sum_k R_k |dq_k| < rho_a + rho_b`` of :mod:`elastic.planners.certify`,
  bisected in
  scalar arithmetic (:meth:`~elastic.planners.ompl_check.ScalarClearance.certify`): every accepted
  motion is
  collision-free between its samples too, and far from obstacles a motion costs two clearances;
- ``motion_check="discrete"``: OMPL's own discrete motion validator (C++), calling the scalar
  callback every ``resolution`` rad in each joint, OMPL's standard set-up.

OMPL's Python bindings (2.0) forward a ``MotionValidator``'s ``checkMotion(s1, s2, lastValid)``
to ``checkMotion(s1, s2)`` without filling ``lastValid``, so the planners that read it (the KPIECE
family) are offered only with ``motion_check="discrete"``. A planner stops at its first exact
solution (the asymptotically optimal ones too: the benchmarks time a first plan) or at
``time_limit``.

OMPL's solution path, from start to goal exactly, is resampled to the resolution and certified
with :func:`elastic.planners.certify.certify_path`; a path that fails is a :class:`PlanningError`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from operator import itemgetter
from types import ModuleType
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from elastic.errors import (
    ElasticError,
    InCollisionError,
    InputError,
    PlanningError,
    UnknownOptionError,
)
from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Scene
from elastic.planners.certify import certify_path
from elastic.planners.grid_graph import WINDOW_MARGIN
from elastic.planners.ompl_check import ScalarClearance
from elastic.planners.trajectory import Trajectory
from elastic.validate import check_resolution_deg, planner_endpoints, positive

PLANNERS: tuple[str, ...] = (
    "RRTConnect",
    "RRT",
    "PRM",
    "BITstar",
    "RRTstar",
    "KPIECE1",
    "BKPIECE1",
    "LBKPIECE1",
)
"""OMPL geometric planners this adapter can build (each needs only the space information)."""

DISCRETE_ONLY: frozenset[str] = frozenset({"KPIECE1", "BKPIECE1", "LBKPIECE1"})
"""Planners that read ``checkMotion``'s ``lastValid``, which a Python validator cannot fill."""

MOTION_CHECKS: tuple[str, ...] = ("certified", "discrete")
"""How motions are validated: the scalar bubble certificate, or OMPL's discrete validator."""


class OmplUnavailableError(ElasticError, ImportError):
    """The optional dependency ``ompl`` is not installed (``pip install .[bench]``)."""


def import_ompl() -> tuple[ModuleType, ModuleType, ModuleType]:
    """``(ompl.base, ompl.geometric, ompl.util)`` with OMPL's console output silenced.

    Raises:
        OmplUnavailableError: ompl is not importable.
    """
    try:
        from ompl import base as ob
        from ompl import geometric as og
        from ompl import util as ou
    except ImportError as exc:
        raise OmplUnavailableError(
            "the OMPL baseline needs the optional 'ompl' package: pip install .[bench]"
        ) from exc
    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    ou.noOutputHandler()
    return ob, og, ou


def ompl_version() -> str | None:
    """The installed ompl distribution's version, or ``None`` when it is missing."""
    from importlib import metadata

    try:
        return metadata.version("ompl")
    except metadata.PackageNotFoundError:
        return None


class OmplPlanner:
    """OMPL planning in the arm's joint space, with the framework's planner contract.

    Args:
        arm: the robot.
        resolution_deg: largest joint change between rows of the result (deg, in
            ``elastic.RESOLUTION_DEG_RANGE``, [0.5, 90]); also
            the spacing of OMPL's discrete motion checks in every joint.
        planner: one of :data:`PLANNERS` (those in :data:`DISCRETE_ONLY` need
            ``motion_check="discrete"``).
        time_limit: OMPL's solve budget (s, > 0).
        simplify: run OMPL's path simplifier (shortcutting, smoothing) on the solution.
        seed: integer >= 0 for deterministic sampling (OMPL's global seed is set to ``seed + 1``
            before each plan, since OMPL rejects 0); ``None`` leaves OMPL's random seed.
        motion_check: one of :data:`MOTION_CHECKS` (module docstring).

    Raises:
        OmplUnavailableError: ompl is not installed.
        InputError, UnknownOptionError: bad arguments.
    """

    warm_start: ClassVar[bool] = True  # run once before serving (elastic.control.plan_service)

    def __init__(
        self,
        arm: PlanarArm,
        resolution_deg: float = 1.0,
        planner: str = "RRTConnect",
        time_limit: float = 1.0,
        simplify: bool = True,
        seed: int | None = None,
        motion_check: str = "certified",
    ) -> None:
        if not isinstance(arm, PlanarArm):
            raise InputError(f"arm must be a PlanarArm, got {type(arm).__name__}")
        res = check_resolution_deg(resolution_deg)
        if planner not in PLANNERS:
            raise UnknownOptionError("planner", planner, PLANNERS)
        if motion_check not in MOTION_CHECKS:
            raise UnknownOptionError("motion_check", motion_check, MOTION_CHECKS)
        if planner in DISCRETE_ONLY and motion_check != "discrete":
            raise InputError(
                f"OMPL {planner} reads the last valid state of a motion, which a Python motion "
                f"validator cannot report: use motion_check='discrete'"
            )
        if seed is not None and (
            isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0
        ):
            raise InputError(f"seed must be an integer >= 0 or None, got {seed!r}")
        self._ob, self._og, self._ou = import_ompl()
        self.arm = arm
        self.resolution_deg = res
        self.resolution = math.radians(res)
        self.planner = planner
        self.time_limit = positive(time_limit, "time_limit")
        self.simplify = bool(simplify)
        self.seed = None if seed is None else int(seed)
        self.motion_check = motion_check

    def __repr__(self) -> str:
        return (
            f"OmplPlanner(resolution_deg={self.resolution_deg}, planner={self.planner!r}, "
            f"time_limit={self.time_limit}, simplify={self.simplify}, seed={self.seed}, "
            f"motion_check={self.motion_check!r})"
        )

    def plan(self, start: ArrayLike, goal: ArrayLike, scene: Scene) -> Trajectory:
        """A certified collision-free trajectory from ``start`` to ``goal`` (rad, ``(n,)`` each).

        Set-up, solve and simplification all happen here, so timing this call times all three.

        Returns:
            Untimed :class:`Trajectory`: row 0 is ``start`` and the last row ``goal``, both
            exactly as given; no joint moves more than ``resolution`` between rows.

        Raises:
            InputError: a malformed start or goal, or beyond the joint bounds of
                ``elastic.MAX_JOINT_ANGLE``, ``elastic.MAX_JOINT_TRAVEL``.
            InCollisionError: start or goal is in collision.
            PlanningError: no exact solution within ``time_limit``, or the path failed to certify.
        """
        n = self.arm.n
        q0, q1 = planner_endpoints(start, goal, n)
        if not isinstance(scene, Scene):
            raise InputError(f"scene must be a Scene, got {type(scene).__name__}")
        lower, upper = (self.arm.lower, self.arm.upper)
        for name, q in (("start", q0), ("goal", q1)):
            if np.any(q < lower) or np.any(q > upper):
                raise InputError(f"{name} {q.tolist()} is outside the joint limits")
        rho = scene.clearance(self.arm, np.vstack((q0, q1)))
        for name, q, r in (("start", q0, rho[0]), ("goal", q1, rho[1])):
            if not r > 0:  # NaN counts as collision
                raise InCollisionError(f"{name} {q.tolist()} is in collision (clearance {r:.4g})")

        rows = self._solve(q0, q1, scene)
        rows[0], rows[-1] = q0, q1  # OMPL copies them; exactly, whatever it does
        path = Trajectory(rows).resample(self.resolution)
        cert = certify_path(self.arm, scene, path.configs)
        if not cert.ok:
            raise PlanningError(
                f"OMPL {self.planner} path is not collision-free between its checked states "
                f"(segment {cert.bad_segment}, min clearance {cert.min_clearance:.3g}); try a "
                f"finer resolution_deg or motion_check='certified'"
            )
        return path

    def _solve(self, q0: NDArray, q1: NDArray, scene: Scene) -> NDArray:
        """OMPL's solution as ``(K, n)`` joint values (rad), start and goal included."""
        ob, og, ou = self._ob, self._og, self._ou
        n = self.arm.n
        if self.seed is not None:
            ou.RNG.setSeed(self.seed + 1)
        space = ob.RealVectorStateSpace(n)
        bounds = ob.RealVectorBounds(n)
        lower, upper = (self.arm.lower, self.arm.upper)  # a limited joint is its interval
        lo = np.maximum(np.minimum(q0, q1) - WINDOW_MARGIN, lower)
        hi = np.minimum(np.maximum(q0, q1) + WINDOW_MARGIN, upper)
        for i in range(n):
            bounds.setLow(i, float(lo[i]))
            bounds.setHigh(i, float(hi[i]))
        space.setBounds(bounds)
        setup = og.SimpleSetup(space)
        si = setup.getSpaceInformation()
        # The longest valid segment is fraction * (the space's maximum extent, its diagonal), a
        # Euclidean length that bounds every joint's change: a check every `resolution` rad.
        extent = float(space.getMaximumExtent())
        si.setStateValidityCheckingResolution(min(1.0, self.resolution / extent))
        angles = _angles(n)
        checks = self._install_checks(si, scene, angles)  # kept alive while OMPL calls them
        states = []
        for q in (q0, q1):
            s = space.allocState()
            for i, v in enumerate(q):
                s[i] = float(v)
            states.append(s)
        setup.setStartAndGoalStates(states[0], states[1])
        objective = ob.PathLengthOptimizationObjective(si)
        objective.setCostThreshold(objective.infiniteCost())  # any path will do: the first one
        setup.setOptimizationObjective(objective)
        setup.setPlanner(getattr(og, self.planner)(si))
        status = setup.solve(self.time_limit)
        if not (status and setup.haveExactSolutionPath()):
            raise PlanningError(
                f"OMPL {self.planner} found no exact solution within {self.time_limit} s "
                f"(status: {status})"
            )
        if self.simplify:
            setup.simplifySolution()
        path = setup.getSolutionPath()
        del checks
        return np.array([angles(path.getState(k)) for k in range(path.getStateCount())], float)

    def _install_checks(
        self, si: Any, scene: Scene, angles: Callable[[Any], tuple[float, ...]]
    ) -> tuple[Any, ...]:
        """Give OMPL's space information ``si`` its state validity checker and, for
        ``motion_check="certified"``, the certifying motion validator; returns them.

        The one place the checks are chosen (``sim.bench.ompl`` overrides it to measure others).
        """
        check = ScalarClearance(self.arm, scene)  # the closed form, for OMPL's one-state calls
        free = check.free

        def is_valid(state: Any) -> bool:
            return free(angles(state))

        si.setStateValidityChecker(is_valid)
        if self.motion_check == "discrete":
            return (is_valid,)
        validator = _certified_validator(self._ob, si, check, angles)
        si.setMotionValidator(validator)
        return is_valid, validator


def _angles(n: int) -> Callable[[Any], tuple[float, ...]]:
    """``state -> (state[0], ..., state[n-1])``, OMPL's cheapest read of a state (about 0.1 us)."""
    if n == 1:
        return lambda state: (state[0],)
    return itemgetter(*range(n))


def _certified_validator(
    ob: ModuleType, si: Any, check: ScalarClearance, angles: Callable[[Any], tuple[float, ...]]
) -> Any:
    """An OMPL ``MotionValidator`` accepting a motion when ``check.certify`` certifies it."""
    certify = check.certify

    class CertifiedMotionValidator(ob.MotionValidator):  # type: ignore[name-defined]
        def checkMotion(self, s1: Any, s2: Any) -> bool:
            return certify(angles(s1), angles(s2))

    return CertifiedMotionValidator(si)
