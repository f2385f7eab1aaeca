"""What the campaign's own controllers share: their command, the goal test, one tick's preamble.

The controllers the campaign compares with the library's
:class:`~elastic.control.replanner.Replanner`
(:class:`~sim.bench.strategies.baselines.OpenLoop`,
:class:`~sim.bench.strategies.baselines.ReplanFromScratch`,
:class:`~sim.bench.strategies.mppi.Mppi`,
:class:`~sim.bench.strategies.fabrics_peer.FabricsController` and the oracle's
:class:`~sim.bench.oracle.player.WitnessPlayer`) are :class:`sim.controller.Controller` s built on
:class:`StrategyController`. It checks their arguments (the arm, the goal, the joint speed limit)
once and each tick's inputs (``q_now``, ``scene``, ``dt``), keeps the controller's clock, the
goal test and the counters, and builds the :class:`StrategyCommand`:

- the goal is reached while ``|q - goal|_inf < GOAL_TOLERANCE`` (max-norm, rad; the goal as
  given, not ``goal + 2 pi k``), the Replanner's default tolerance; the first tick there reports
  ``goal_reached``;
- a controller that starts holding still reports ``hold`` with why, counted in ``holds``;
- the command's velocity is ``qdot = (q - q_now) / dt`` (rad/s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from elastic.control.events import Event
from elastic.errors import InputError
from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Scene
from elastic.params import ReplannerParams
from elastic.validate import as_config, positive

GOAL_TOLERANCE = ReplannerParams().goal_tolerance  # rad, max-norm of the joint error


@dataclass(frozen=True, eq=False)
class StrategyCommand:
    """What a campaign controller asks for this tick (duck-compatible with ``Command``).

    Attributes:
        q: ``(n,)`` configuration to be at after ``dt`` (rad).
        qdot: ``(n,)`` joint velocity ``(q - q_now) / dt`` (rad/s).
        status: always None (no strip).
        events: this tick's :class:`~elastic.control.events.Event` records.
        mode: what the controller did, e.g. "follow", "goal" or "hold".
        certificate: "unchecked" unless the controller certifies its motion (then "robust",
            "predicted" or "none", as :func:`elastic.control.motion.certified_step`).
        clearance: the clearance at ``q_now`` (length units) when the controller measured it,
            else nan (the episode then measures it).
    """

    q: NDArray
    qdot: NDArray
    status: None
    events: tuple[Event, ...]
    mode: str
    certificate: str = "unchecked"
    clearance: float = math.nan


class StrategyController:
    """Base of the campaign's controllers: checked arguments, the clock, the goal, the counters.

    A subclass's ``step(q_now, scene, dt)`` starts with :meth:`_begin` and ends with
    :meth:`_command`; in between it decides with :meth:`_at_goal`, :meth:`_reached`,
    :meth:`_toward_goal` and :meth:`_hold`.

    Args:
        arm: the robot.
        goal: ``(n,)`` the goal configuration (rad), as given.
        max_joint_speed: rad/s (> 0), the speed limit of every joint.

    Attributes:
        time: the controller's clock (s), the sum of the ticks' ``dt``.
        strip: None (no strip for the recorder to draw).
        breaks, fallbacks, fallback_failures, evasions, holds: the counters of
            :class:`sim.controller.Controller` (a subclass counts those it has).

    Raises:
        InputError: ``arm`` is not a PlanarArm, ``goal`` not ``(n,)`` finite, or
            ``max_joint_speed`` not > 0.
    """

    def __init__(self, arm: PlanarArm, goal: ArrayLike, max_joint_speed: float) -> None:
        if not isinstance(arm, PlanarArm):
            raise InputError(f"arm must be a PlanarArm, got {type(arm).__name__}")
        self.arm = arm
        self.goal = as_config(goal, arm.n, "goal").copy()
        self.max_joint_speed = positive(max_joint_speed, "max_joint_speed")
        self.strip = None
        self.time = 0.0
        self.breaks = self.fallbacks = self.fallback_failures = self.evasions = self.holds = 0
        self._done = False
        self._mode = "none"

    @property
    def done(self) -> bool:
        """True while the arm rests at the goal (within :data:`GOAL_TOLERANCE`)."""
        return self._done

    @property
    def mode(self) -> str:
        """The last command's mode ("none" before any)."""
        return self._mode

    def step(self, q_now: ArrayLike, scene: Scene, dt: float) -> StrategyCommand:
        """The command for the tick of ``dt`` s that starts at ``q_now`` (rad) among ``scene``."""
        raise NotImplementedError

    def _begin(self, q_now: ArrayLike, scene: Scene, dt: float) -> tuple[NDArray, float]:
        """The tick's checked inputs ``(q_now (n,), dt)``; the clock advances by ``dt``.

        Raises:
            InputError: ``q_now`` not ``(n,)`` finite, ``scene`` not a Scene, ``dt`` not > 0.
        """
        q0 = as_config(q_now, self.arm.n, "q_now")
        if not isinstance(scene, Scene):
            raise InputError(f"scene must be a Scene, got {type(scene).__name__}")
        dt = positive(dt, "dt")
        self.time += dt
        return q0, dt

    def _at_goal(self, q: NDArray) -> bool:
        """``|goal - q|_inf < GOAL_TOLERANCE`` (a NaN is not at the goal)."""
        return bool(np.max(np.abs(self.goal - q)) < GOAL_TOLERANCE)

    def _reached(self, at_goal: bool, events: list[Event]) -> None:
        """``done = at_goal``; a ``goal_reached`` event when the arm has just arrived."""
        if at_goal and not self._done:
            events.append(Event("goal_reached", self.time, "arrived at the goal"))
        self._done = at_goal

    def _toward_goal(self, q0: NDArray, limit: float) -> NDArray:
        """``(n,)``: ``q0`` moved toward the goal, at most ``limit`` rad per joint."""
        return q0 + np.clip(self.goal - q0, -limit, limit)

    def _hold(self, events: list[Event], why: str) -> None:
        """Count a hold and report it (``hold`` event, ``reason=why``)."""
        self.holds += 1
        events.append(Event("hold", self.time, f"holding: {why}", reason=why))

    def _command(
        self,
        q: NDArray,
        q0: NDArray,
        dt: float,
        events: list[Event],
        mode: str,
        certificate: str = "unchecked",
        clearance: float = math.nan,
    ) -> StrategyCommand:
        """The tick's command to be at ``q`` after ``dt`` s from ``q0``; ``mode`` becomes the
        controller's."""
        self._mode = mode
        return StrategyCommand(q, (q - q0) / dt, None, tuple(events), mode, certificate, clearance)
