"""The global planner of a planar arm: the paper's straight lines, a grid search, sampling.

:class:`GlobalPlanner` offers the paper's simplistic straight-line planner (Fixter's "four ways
around the torus", checked directly or against the C-space grid of
:mod:`elastic.planners.cspace_grid` as the paper did), one grid search complete at the resolution
for arms of 1 to 3 links (:mod:`elastic.planners.grid_search`; the paper's 2-link arm is its
``n = 2`` case) and RRT-Connect with certified motions for any arm (:mod:`elastic.planners.rrt`).
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from elastic.errors import InCollisionError, InputError, PlanningError, UnknownOptionError
from elastic.geometry.angles import TWO_PI, wrap_angle
from elastic.geometry.arm import ELBOWS, PlanarArm
from elastic.geometry.scene import Scene
from elastic.planners import grid_astar
from elastic.planners.certify import certify_path
from elastic.planners.cspace_grid import cspace_grid, grid_size
from elastic.planners.grid_graph import MAX_LINKS, MAX_VERTICES, Window, query_window
from elastic.planners.grid_search import grid_search
from elastic.planners.rrt import RRTConnect
from elastic.planners.segments import SegmentChecker, shortcut
from elastic.planners.trajectory import Trajectory
from elastic.validate import (
    as_float_array,
    check_resolution_deg,
    planner_endpoints,
    planner_start,
    positive,
)

METHODS: tuple[str, ...] = ("auto", "straight", "paper", "grid", "sampling")

COARSE_DEG = 5.0
"""The spacing (degrees) at which ``"auto"`` tries the grid before the planner's resolution: on
the paper's scene 1b (its straight line blocked) the grid at 1 degree, 360^2 cells, cost 15x the
straight line of the other scenes; at 5 degrees it is 72^2."""
CERTIFY_DEPTH = 10
"""Bisection depth of the final certificate of a path (``certify_path``'s default)."""


def four_ways(start: NDArray, goal: NDArray) -> NDArray:
    """``(W, n)`` images of ``goal`` reached from ``start`` each joint the short or the long way.

    The short way is ``dq_k = wrap_angle(goal_k - start_k)``, the long way ``dq_k - sign(dq_k) 2
    pi`` (Fixter 2003, Fig. 3: the four straight paths on the torus for 2 joints); a joint that need
    not move (dq_k = 0) has only the short way. Returns ``start + dq`` sorted by ``|dq|``: the
    ends :meth:`GlobalPlanner.plan_to_point` may choose among, whose goal is a point, not angles.
    """
    dq = wrap_angle(goal - start)
    ways = [np.unique([d, d - np.sign(d) * TWO_PI]) for d in dq]
    grid = np.meshgrid(*ways, indexing="ij")
    cand = np.stack([g.ravel() for g in grid], axis=-1)
    return start + cand[np.argsort(np.linalg.norm(cand, axis=1), kind="stable")]


class GlobalPlanner:
    """Global planner in the configuration space of a planar arm.

    A plan ends at the goal as given: joint values are real numbers, and a goal a full turn away
    from the start is a full turn of motion (:meth:`plan_to_point`, whose goal is a point, may
    choose the turn). Methods:

        - ``"straight"``: the paper's simplistic planner (Fixter 2003): the straight joint-space
          line from start to goal, sampled every ``resolution_deg``, when its samples are free and
          ``certify_path`` certifies it between samples. For :meth:`plan_to_point` the candidates
          are the paper's four ways around the torus to each elbow solution (:func:`four_ways`),
          the shortest certified one wins. Any number of joints.
        - ``"paper"``: the same candidates checked against the grid cells of :func:`cspace_grid`
          (computed first, as the paper did), then certified. 2-link arms.
        - ``"grid"``: a shortest path in the ``3^n - 1``-connected grid with certified edges
          (8-connected for 2 links), complete at the resolution, then greedy shortcutting; arms of
          1 to 3 links (:mod:`elastic.planners.grid_search`: compiled A*,
          :mod:`elastic.planners.grid_astar`, or its numpy reference).
        - ``"sampling"``: RRT-Connect with certified motions (:mod:`elastic.planners.rrt`), seeded,
          ``max_rounds`` rounds; any number of joints.
        - ``"auto"``: straight first, then grid for up to 3 links (first at
          :data:`COARSE_DEG` when the resolution is finer, then at the resolution: a coarse grid
          finds most ways in a fraction of the time, and the fine one keeps it complete; where
          the grid fits in
          ``elastic.planners.cspace_chain.MAX_CELLS`` cells and
          ``elastic.planners.grid_graph.MAX_VERTICES`` vertices), else sampling: every arm has a
          fallback.

    straight and paper are incomplete: they fail when every candidate line collides (for
    :meth:`plan`, the one line to the goal as given); sampling is probabilistically complete
    (it fails when ``max_rounds`` rounds find no path). A limited joint is an interval, never
    wrapped: every method keeps its rows within the limits.

    Args:
        arm: the robot.
        resolution_deg: grid spacing and the largest joint step between output rows (degrees,
            in ``elastic.RESOLUTION_DEG_RANGE``, [0.5, 90]).
        method: one of :data:`METHODS`.
        margin: required clearance along the path (length units, >= 0).
        wrap: treat the joints as continuous (angles modulo 2 pi, the paper's torus): a plan may
            end at ``goal + 2 pi k``, the first of :func:`four_ways` (shortest first) the method
            reaches; ``Trajectory.end`` then equals ``goal`` only modulo 2 pi. For reproducing
            the paper; off by default, so a plan ends at the goal as given. Limited joints
            never wrap.
        seed: the sampling planner's seed (an integer >= 0): plans are deterministic.
        max_rounds: the sampling planner's budget of extend-and-connect rounds (>= 1).

    The scene is treated as static (obstacle velocities are ignored).
    """

    warm_start: ClassVar[bool] = True  # run once before serving (elastic.control.plan_service)

    def __init__(
        self,
        arm: PlanarArm,
        resolution_deg: float = 5.0,
        method: str = "auto",
        margin: float = 0.0,
        wrap: bool = False,
        seed: int = 0,
        max_rounds: int = 5000,
    ) -> None:
        if not isinstance(arm, PlanarArm):
            raise InputError(f"arm must be a PlanarArm, got {type(arm).__name__}")
        if method not in METHODS:
            raise UnknownOptionError("method", method, METHODS)
        if method == "paper" and not (arm.n == 2 and arm.plain):
            raise InputError(
                f"method 'paper' needs a 2-link arm without limits, base or per-link radii: {arm!r}"
            )
        if method == "grid" and arm.n > MAX_LINKS:
            raise InputError(
                f"method 'grid' plans for up to {MAX_LINKS} links; this arm has {arm.n} "
                "(use 'sampling' or 'auto')"
            )
        self.arm = arm
        self.resolution_deg = check_resolution_deg(resolution_deg)
        self.step = float(np.radians(self.resolution_deg))
        self.method = method
        self.margin = positive(margin, "margin", allow_zero=True)
        if not isinstance(wrap, bool):
            raise InputError(f"wrap must be a bool, got {wrap!r}")
        self.wrap = wrap
        self.sampler = RRTConnect(arm, self.resolution_deg, self.margin, seed, max_rounds)
        if method in ("auto", "grid", "sampling"):  # before a control loop needs them:
            grid_astar.warm_up(min(arm.n, MAX_LINKS))  # the grid's and the certificates' kernels

    def __repr__(self) -> str:
        return (
            f"GlobalPlanner({self.arm!r}, resolution_deg={self.resolution_deg}, "
            f"method={self.method!r}, margin={self.margin}, wrap={self.wrap}, "
            f"seed={self.sampler.seed}, max_rounds={self.sampler.max_rounds})"
        )

    def plan(self, start: ArrayLike, goal: ArrayLike, scene: Scene) -> Trajectory:
        """A certified collision-free trajectory from ``start`` to the configuration ``goal``.

        Returns:
            :class:`Trajectory` with ``configs (K, n)``: row 0 is ``start`` and the last row
            ``goal``, both exactly as given (with ``wrap``, ``goal + 2 pi k``); no joint changes
            by more than ``resolution_deg``.

        Raises:
            InputError: bad shapes, non-finite values, joint values beyond
                ``elastic.MAX_JOINT_ANGLE`` / ``elastic.MAX_JOINT_TRAVEL``, or outside the
                arm's joint limits.
            InCollisionError: start or goal collides.
            PlanningError: no path found by the method.
        """
        q0, qg = self._check(start, goal, scene)
        self._require_free(np.vstack((q0, qg)), scene, ("start", "goal"))
        return self._plan(q0, self._images(q0, qg) if self.wrap else [qg], scene)

    def _images(self, start: NDArray, goal: NDArray) -> list[NDArray]:
        """:func:`four_ways` with every limited joint at its goal value (it never wraps),
        shortest first."""
        ways = four_ways(start, goal)
        lim = self.arm.limited
        ways[:, lim] = goal[lim]
        _, keep = np.unique(ways, axis=0, return_index=True)
        ways = ways[np.sort(keep)]
        order = np.argsort(np.linalg.norm(ways - start, axis=1), kind="stable")
        return list(ways[order])

    def plan_to_point(self, start: ArrayLike, xy: ArrayLike, scene: Scene) -> Trajectory:
        """A trajectory from ``start`` to either elbow solution reaching the end-effector ``xy``.

        The last row is an elbow solution plus whole turns: the shortest of the four ways around
        the torus (:func:`four_ways`) whose path is free and certified, or for the grid search the
        nearest reachable image within the search window.

        Raises:
            UnreachableError: ``xy`` outside the arm's annulus; InCollisionError: start collides
            or both goal solutions do; PlanningError: no path to either solution.
        """
        q0 = self._check(start, None, scene)[0]
        p = as_float_array(xy, "xy", (2,))
        self._require_free(q0[None], scene, ("start",))
        goals: list[NDArray] = []
        for elbow in ELBOWS:
            q = self.arm.ik(p, elbow)  # type: ignore[arg-type]
            if not any(np.allclose(wrap_angle(q - g), 0.0, atol=1e-12) for g in goals):
                goals.append(q)
        rho = scene.clearance(self.arm, np.array(goals))
        free = [g for g, r in zip(goals, rho, strict=True) if r > self.margin]
        if not free:
            raise InCollisionError(
                f"every goal configuration for point {p.tolist()} is in collision: "
                f"clearances {np.round(rho, 6).tolist()} <= margin {self.margin}"
            )
        ends = [w for g in free for w in self._images(q0, g)]
        return self._plan(q0, sorted(ends, key=lambda e: float(np.linalg.norm(e - q0))), scene)

    def _check(
        self, start: ArrayLike, goal: ArrayLike | None, scene: Scene
    ) -> tuple[NDArray, NDArray]:
        """``(start, goal)`` checked (``(start, start)`` without a goal), and the scene's type."""
        if not isinstance(scene, Scene):
            raise InputError(f"scene must be a Scene, got {type(scene).__name__}")
        if goal is None:
            q0 = planner_start(start, self.arm.n, "start")
            qg = q0
        else:
            q0, qg = planner_endpoints(start, goal, self.arm.n)
        lower, upper = (self.arm.lower, self.arm.upper)
        for name, q in (("start", q0), ("goal", qg)):
            if np.any(q < lower) or np.any(q > upper):
                raise InputError(
                    f"{name} {q.tolist()} is outside the joint limits [{lower.tolist()}, "
                    f"{upper.tolist()}]"
                )
        return q0, qg

    def _require_free(self, q: NDArray, scene: Scene, names: tuple[str, ...]) -> None:
        """Raise InCollisionError for the first of the configurations ``q (len(names), n)`` whose
        clearance is not above the margin (one batched clearance)."""
        rho = scene.clearance(self.arm, q)
        for name, qi, r in zip(names, q, rho, strict=True):
            if not r > self.margin:  # NaN counts as collision
                raise InCollisionError(
                    f"{name} configuration {qi.tolist()} is in collision: clearance "
                    f"{float(r):.6g} <= margin {self.margin}"
                )

    def _plan(self, start: NDArray, goals: list[NDArray], scene: Scene) -> Trajectory:
        if self.method in ("straight", "paper", "auto"):
            rows = self._straight(start, goals, scene, use_grid=self.method == "paper")
            if rows is not None:
                return Trajectory(rows)
            if self.method != "auto":
                raise PlanningError(
                    f"no certified straight joint-space line from {start.tolist()} to the goal "
                    f"at resolution {self.resolution_deg:g} deg (method {self.method!r} is "
                    "incomplete; try method='grid' or 'sampling')"
                )
        query = _GridQuery(self.arm, start, goals)
        use_grid = self.method == "grid" or (
            self.method == "auto" and query.window(self.resolution_deg) is not None
        )
        if use_grid:
            # certified rows (a non-finite one has NaN clearance), fresh: nothing to check
            return Trajectory._trusted(self._coarse_first(query, scene), None).resample(self.step)
        return Trajectory(self.sampler.plan(start, goals[0], scene)).resample(self.step)

    def _straight(
        self, start: NDArray, goals: list[NDArray], scene: Scene, *, use_grid: bool
    ) -> NDArray | None:
        """Rows of the shortest certified straight line to one of ``goals``, or None."""
        cand = np.array(goals) - start
        steps = np.maximum(1, np.ceil(np.max(np.abs(cand), axis=1) / self.step - 1e-12))
        steps = steps.astype(int)
        owner = np.repeat(np.arange(len(cand)), steps + 1)
        first = np.repeat(np.cumsum(steps + 1) - (steps + 1), steps + 1)
        frac = (np.arange(owner.size) - first) / steps[owner]
        samples = start + frac[:, None] * cand[owner]
        if use_grid:
            cs = cspace_grid(self.arm, scene, self.resolution_deg, margin=self.margin)
            n = len(cs.angles)
            cell = np.mod(np.round(samples / cs.step).astype(int), n)
            hit = cs.occupied[cell[:, 0], cell[:, 1]]
        else:
            clear = scene.kernel(self.arm).clearance(samples)  # validated end points
            hit = ~(clear > self.margin)  # NaN is a hit
        blocked = np.bincount(owner, weights=hit, minlength=len(cand)) > 0
        for c in np.flatnonzero(~blocked):
            rows = samples[owner == c]
            rows[-1] = goals[c]  # exactly, not start + (goal - start)
            if certify_path(self.arm, scene, rows, margin=self.margin).ok:
                return rows
        return None

    def _coarse_first(self, query: _GridQuery, scene: Scene) -> NDArray:
        """``"auto"``: the grid at :data:`COARSE_DEG` when finer than that was asked and it
        fits, else (or when it finds no path) at the resolution; one segment checker for
        both."""
        res = self.resolution_deg
        coarse = self.method == "auto" and res < COARSE_DEG
        check = SegmentChecker(self.arm, scene, self.margin)
        if coarse and query.window(COARSE_DEG) is not None:
            try:
                return self._grid(query, scene, COARSE_DEG, check)
            except PlanningError:
                pass
        return self._grid(query, scene, res, check)

    def _grid(self, query: _GridQuery, scene: Scene, res: float, check: SegmentChecker) -> NDArray:
        win = query.window(res)
        if win is None:
            raise InputError(
                f"the grid at {res:g} deg over this query's window exceeds {MAX_VERTICES} "
                f"vertices or {grid_size(res)}^{self.arm.n} cells exceed "
                "elastic.planners.cspace_chain.MAX_CELLS: use a coarser resolution or 'sampling'"
            )
        start, goals = query.start, query.goals
        rows, _ = grid_search(self.arm, scene, start, goals, self.margin, res, check, win)
        rows = shortcut(check, rows)
        if not _certified(check, rows):  # the edges were certified: a bug, never return it
            raise PlanningError("internal: the grid path failed certification")
        return rows


class _GridQuery:
    """A plan's start and goals and their grid windows (:func:`query_window`), each computed
    once per resolution."""

    def __init__(self, arm: PlanarArm, start: NDArray, goals: list[NDArray]) -> None:
        self.arm, self.start, self.goals = arm, start, goals
        self._windows: dict[int, Window | None] = {}

    def window(self, res: float) -> Window | None:
        """The window at ``res`` degrees, None where the grid search cannot plan the query."""
        n_cells = grid_size(res)
        if n_cells not in self._windows:
            self._windows[n_cells] = query_window(self.arm, self.start, self.goals, n_cells)
        return self._windows[n_cells]


def _certified(check: SegmentChecker, rows: NDArray) -> bool:
    """``certify_path(arm, scene, rows, margin=...).ok`` (static scene: the rows' clearance above
    the margin, every segment by the bubble bound bisected to :data:`CERTIFY_DEPTH`) by the
    checker's compiled kernels, with the checker the grid search built: the numpy certificate
    took 25 % of a 1-degree plan on the paper's scene 1b (``tests/test_global_coarse.py``
    compares the two verdicts). The straight line keeps ``certify_path``: building a checker
    costs more than its few rows."""
    rho = check.rho(rows)
    if not (rho > 0).all():  # NaN counts as collision
        return False
    return bool(check.free(rows[:-1], rows[1:], rho[:-1], rho[1:], CERTIFY_DEPTH).all())
