"""Strategy ``fabrics``: optimization fabrics (the ``fabrics`` package on PyPI) as a controller.

A reactive planner for arms among moving obstacles that a Python user would pick instead of the
elastic strip: Ratliff et al., "Optimization fabrics" (2020), and Spahn et al., "Dynamic
optimization fabrics for motion generation" (2023), whose package this drives. It runs in a
worker process in its own venv (:mod:`~sim.bench.strategies.fabrics_client`); each tick sends
``q, qdot``, the goal and the obstacles and gets a joint acceleration back.

Per tick of ``dt`` (:meth:`FabricsController.step`):

1. Obstacles: every circle as itself; every polygon as its bounding circle (centred at the mean
   of its vertices, radius the farthest vertex: conservative, fabrics' moving obstacles are
   spheres); with their velocities, zero acceleration. The obstacle count is fixed when the
   planner is built (the episode's ``n_obstacles``); missing ones are parked far away.
2. Arm: points along every link at most ``point_spacing`` apart (:func:`collision_points`),
   spheres of radius ``link_radius + body_margin``. If every sphere clears a disc, the link
   capsule clears it by at least :func:`guaranteed_clearance` (0.63 for points 2 apart, spheres
   of radius 1, a disc of radius 1 and links of radius 0.1).
3. Action: ``qddot = compute_action(...)``; the command is
   ``qdot' = clip(qdot + dt qddot, -v, v)``, ``q' = q + dt qdot'`` with ``v`` the episode's
   ``max_joint_speed`` (every strategy's command respects it). ``qdot`` is the velocity
   commanded last tick (the world's links move exactly as commanded). Ticks where the clamp
   was active are counted (``clamp_ticks``).
4. Goal: when ``|goal - q|_inf < GOAL_TOLERANCE`` and fabrics' command stays inside the
   tolerance, the arm steps onto the goal and rests (``done``, ``goal_reached`` once), as every
   strategy does; when fabrics moves it out (an obstacle comes), its command is followed.

Pathologies are counted, not hidden (:meth:`FabricsController.diagnostics`): ``compute_action``
returns exactly zero when the action's magnitude is above 1e6 or below 1e-6 (``zeroed_large``,
``zeroed_small``; the arm then coasts at its velocity, mode ``coast``), and a non-finite action
(``nonfinite``, also coasted). The largest magnitude seen is ``max_action``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from elastic.control.events import Event
from elastic.errors import InputError
from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Scene
from elastic.validate import positive
from sim.bench.strategies.base import StrategyCommand, StrategyController
from sim.bench.strategies.fabrics_client import WORKER, FabricsWorker
from sim.bench.strategies.fabrics_wire import OBSTACLE_FIELDS, setup_message

LARGE_ACTION = 1e6
"""rad/s^2: ``compute_action`` returns zero above this magnitude (and below 1e-6)."""
SMALL_ACTION = 1e-6
PARKED = 1e4
"""Length units: where the obstacles a scene lacks are parked (the arm reaches 17)."""


@dataclass(frozen=True)
class FabricsParams:
    """The fabrics strategy's settings (the values chosen on held-out seeds: :data:`TUNED`).

    Attributes:
        goal_weight: weight of the joint-space goal attractor (> 0; fabrics' default 1).
        body_margin: sphere radius of the collision points minus the link radius (length, > 0).
        point_spacing: largest arc length between collision points on a link (length, > 0).
        planner: ``FabricPlannerConfig`` overrides, ``(field, expression)`` pairs (fabrics'
            defaults when empty), e.g. ``(("collision_geometry", "..."),)``.
        build_timeout: s to wait for the worker to start and build.
        tick_timeout: s to wait for one action.
    """

    goal_weight: float = 1.0
    body_margin: float = 0.9
    point_spacing: float = 2.0
    planner: tuple[tuple[str, str], ...] = field(default=())
    build_timeout: float = 300.0
    tick_timeout: float = 30.0

    def __post_init__(self) -> None:
        for name in ("goal_weight", "body_margin", "point_spacing"):
            positive(getattr(self, name), name)
        for name in ("build_timeout", "tick_timeout"):
            positive(getattr(self, name), name)
        if not all(isinstance(k, str) and isinstance(v, str) for k, v in self.planner):
            raise InputError(f"planner overrides must be (str, str) pairs, got {self.planner!r}")


TUNED = FabricsParams(goal_weight=16.0, body_margin=0.4, point_spacing=2.0)
"""The campaign's setting, chosen on held-out seeds (1000+) by
:mod:`~sim.bench.strategies.fabrics_tune`'s goal-weight and body-margin stages (its
collision-term stage not yet run): the sweep is in ``docs/FABRICS.md``."""


def collision_points(lengths: Sequence[float], spacing: float) -> list[tuple[int, float]]:
    """``(link, s)`` of the points on every link: ``m = ceil(L / spacing)`` per link of length
    ``L``, at ``s = L j / m`` for ``j = 1..m`` (the base, which never moves, has none; a link's
    end is the next link's start, so it is listed once)."""
    spacing = positive(spacing, "spacing")
    out = []
    for k, length in enumerate(lengths):
        m = max(1, math.ceil(float(length) / spacing - 1e-9))
        out += [(k, float(length) * j / m) for j in range(1, m + 1)]
    return out


def guaranteed_clearance(
    spacing: float, body_radius: float, obstacle_radius: float, link_radius: float
) -> float:
    """The least clearance of a link capsule from a disc that clears every point's sphere.

    ``sqrt(max((r + rho)^2 - h^2 / 4, 0)) - r - link_radius``, for the part of the link from its
    first point to its end (``h``: the points' spacing, ``rho``: their spheres' radius, ``r``:
    the disc's): the worst disc sits on the bisector of two neighbouring points, touching both
    spheres. Between the base and the first point (``h`` from the base) nothing is checked; the
    world's pedestal (radius 2) keeps obstacles off it.
    """
    reach = (obstacle_radius + body_radius) ** 2 - spacing**2 / 4
    return math.sqrt(max(reach, 0.0)) - obstacle_radius - link_radius


def obstacle_rows(scene: Scene, m: int) -> NDArray:
    """``(m, 5)`` rows ``(x, y, vx, vy, r)``: circles as they are, polygons as their bounding
    circles, the rows a scene lacks parked at ``(PARKED + 10 i, PARKED)`` at rest.

    Raises:
        InputError: the scene has more than ``m`` obstacles (the planner was built for ``m``).
    """
    obstacles = scene.obstacles
    if len(obstacles) > m:
        raise InputError(
            f"the fabrics planner was built for {m} obstacles, the scene has {len(obstacles)}"
        )
    rows = np.zeros((m, OBSTACLE_FIELDS))
    rows[:, 0], rows[:, 1], rows[:, 4] = PARKED + 10.0 * np.arange(m), PARKED, 1.0
    for i, ob in enumerate(obstacles):  # a Polygon's center and radius: its bounding circle
        rows[i] = (*ob.center, *ob.velocity, ob.radius)
    return rows


class FabricsController(StrategyController):
    """Drives the arm toward ``goal`` with a fabrics planner in a worker process.

    Args:
        arm: the arm (its link lengths).
        goal: ``(n,)`` the goal (rad), as given.
        max_joint_speed: the speed limit of every joint (rad/s).
        link_radius: half-width of the links (length; default ``arm.link_radius``).
        n_obstacles: obstacles the planner is built for (the episode's count).
        params: the settings (default :data:`TUNED`).
        python, script: the worker's interpreter (default the fabrics venv's) and script
            (default the fabrics worker; a test double passes its own).

    It is a :class:`~sim.controller.Controller` with ``close()`` and a context manager; the
    worker is started here (its build time is not a tick's) and ends with :meth:`close`.

    Raises:
        InputError: bad arguments; FabricsWorkerError: the worker failed to start or build.
    """

    def __init__(
        self,
        arm: PlanarArm,
        goal: ArrayLike,
        *,
        max_joint_speed: float = 1.0,
        link_radius: float | None = None,
        n_obstacles: int,
        params: FabricsParams = TUNED,
        python: Path | str | None = None,
        script: Path | str = WORKER,
    ) -> None:
        if not isinstance(params, FabricsParams):
            raise InputError(f"params must be FabricsParams, got {type(params).__name__}")
        if isinstance(n_obstacles, bool) or not isinstance(n_obstacles, int) or n_obstacles < 0:
            raise InputError(f"n_obstacles must be an integer >= 0, got {n_obstacles!r}")
        super().__init__(arm, goal, max_joint_speed)
        self.params, self.n_obstacles = params, n_obstacles
        radius = arm.link_radius if link_radius is None else link_radius
        self.body_radius = positive(radius, "link_radius", allow_zero=True) + params.body_margin
        self.points = collision_points(arm.lengths.tolist(), params.point_spacing)
        setup = setup_message(
            arm.lengths.tolist(), self.points, n_obstacles, self.body_radius, params.goal_weight,
            dict(params.planner),
        )  # fmt: skip
        self.worker = FabricsWorker(
            setup, python=python, script=script,
            build_timeout=params.build_timeout, tick_timeout=params.tick_timeout,
        )  # fmt: skip
        self._qdot = np.zeros(arm.n)
        self.stats: dict[str, Any] = dict.fromkeys(
            ("ticks", "zero_actions", "zeroed_large", "zeroed_small", "nonfinite", "clamp_ticks"), 0
        )
        self.stats["max_action"] = 0.0
        self.compute_ms: list[float] = []
        self.round_trip_ms: list[float] = []

    @property
    def mode(self) -> str:
        """The last command's mode: "follow", "coast" (the action came back zero), "goal"."""
        return self._mode

    def step(self, q_now: ArrayLike, scene: Scene, dt: float) -> StrategyCommand:
        """One control tick: the configuration to be at ``dt`` s after ``q_now``."""
        q0, dt = self._begin(q_now, scene, dt)
        rows = obstacle_rows(scene, self.n_obstacles)
        t0 = time.perf_counter()
        action = self.worker.tick(q0, self._qdot, self.goal, rows)
        self.round_trip_ms.append(1e3 * (time.perf_counter() - t0))
        self.compute_ms.append(1e3 * action.seconds)
        qddot = self._count(action.qddot, action.magnitude)
        v = self.max_joint_speed
        qdot = self._qdot + dt * qddot
        clamped = np.clip(qdot, -v, v)
        self.stats["clamp_ticks"] += int(np.any(clamped != qdot))
        q = q0 + dt * clamped
        events: list[Event] = []
        mode = "follow" if np.any(qddot) else "coast"
        at_goal = self._at_goal(q0) and self._at_goal(q)  # and fabrics keeps it there
        self._reached(at_goal, events)
        if at_goal:
            q, clamped, mode = self._toward_goal(q0, v * dt), np.zeros(self.arm.n), "goal"
        self._qdot = clamped
        return self._command(q, q0, dt, events, mode)

    def _count(self, qddot: NDArray, magnitude: float) -> NDArray:
        """Count this action's pathologies; the acceleration to apply (zero if not finite)."""
        s = self.stats
        s["ticks"] += 1
        if not (np.isfinite(qddot).all() and math.isfinite(magnitude)):
            s["nonfinite"] += 1
            return np.zeros(self.arm.n)
        s["max_action"] = max(s["max_action"], magnitude)
        if not np.any(qddot):
            s["zero_actions"] += 1
            s["zeroed_large"] += int(magnitude > LARGE_ACTION)
            s["zeroed_small"] += int(magnitude < SMALL_ACTION)
        return qddot

    def diagnostics(self) -> dict[str, Any]:
        """Counts of this controller's pathologies and its costs (keys starting with ``wall``
        or ``tick_ms`` are wall-clock: ms per tick of ``compute_action`` in the worker and of
        the round trip seen here, s to start and build)."""
        return {
            **self.stats,
            "wall_start_seconds": [self.worker.start_seconds],
            "wall_build_seconds": [float(self.worker.info.get("build_seconds", math.nan))],
            "tick_ms_compute": list(self.compute_ms),
            "tick_ms_round_trip": list(self.round_trip_ms),
        }

    def close(self) -> None:
        """End the worker (idempotent); the controller cannot step afterwards."""
        self.worker.close()

    def __enter__(self) -> FabricsController:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def fabrics_factory(params: FabricsParams = TUNED) -> Any:
    """The controller factory ``factory(arm, goal, config)`` of strategy ``fabrics`` with
    ``params`` (``config``: an :class:`~sim.episode.EpisodeConfig`)."""

    def factory(arm: PlanarArm, goal: NDArray, config: Any) -> FabricsController:
        return FabricsController(
            arm, goal, max_joint_speed=float(config.max_joint_speed),
            link_radius=arm.link_radius, n_obstacles=int(config.n_obstacles),
            params=params,
        )  # fmt: skip

    return factory
