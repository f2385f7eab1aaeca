"""The lookahead's full search: a space-time plan that may wait, as a plan request.

:class:`ContinuationPlanner` serves the role "spacetime" of :mod:`elastic.control.planning`: it
runs :meth:`elastic.spacetime.planner.SpaceTimePlanner.search` (the (q, t) reachability sweep,
waiting allowed) from the request's start toward the goal over ``H + s`` for each ``s`` of
``search_slack`` in turn until one finds a continuation, among the request's obstacles
predicted and inflated by the lookahead's margin, and answers a
:class:`~elastic.spacetime.timed.TimedMotion` (times from the request's snapshot) that ends at
the goal or holds the reachable configuration closest to it, or a
:class:`~elastic.errors.PlanningError`.

:class:`ContinuationSearch` is the replanner's service for it, beside the plan handler's (one
outstanding request each, so a search never cancels a fallback plan): with ``fallback_mode``
"sync" the search runs inside the tick that asks (:class:`~elastic.control.planning.SyncPlanning`;
about 10-30 ms for the paper arm at 2 degrees), with "process" or "thread" in a worker of that
kind beside the loop (:class:`~elastic.control.planning.AsyncPlanning`, the same release rule as
the fallback's plans: usable from the first snapshot at least its wall-clock latency after the
request). The worker is started on construction, beside the plan handler's (forking in a tick
cost it 10-20 ms here), and stopped by :meth:`ContinuationSearch.close`. The sweep's kernels
release the interpreter's lock (numba ``nogil``).
"""

from __future__ import annotations

import math
import time
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from elastic.control.plan_service import make_planning
from elastic.control.planning import Planning, PlanOutcome, PlanRequest, StripFactory
from elastic.errors import PlanningError
from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Scene
from elastic.spacetime.margin import Margin
from elastic.spacetime.params import LookaheadParams
from elastic.spacetime.planner import SpaceTimePlanner
from elastic.spacetime.timed import TimedMotion

ROLE = "spacetime"


class ContinuationPlanner:
    """``plan(start, goal, scene) -> TimedMotion`` by the space-time sweep (module docstring).

    Args:
        planners: the sweeps to try in turn (their arm, speed limit, lattice and horizon).
        margin: δ(τ) of the prediction.
    """

    warm_start: ClassVar[bool] = True  # run once before serving (elastic.control.plan_service)

    def __init__(self, planners: tuple[SpaceTimePlanner, ...], margin: Margin) -> None:
        self.planners, self.margin = planners, margin

    def plan(self, start: ArrayLike, goal: ArrayLike, scene: Scene) -> TimedMotion:
        """The first certified continuation of the sweeps (the longest horizon first), or
        :class:`~elastic.errors.PlanningError` (the last sweep's reason)."""
        reason = "no sweep"
        q0 = np.asarray(start, dtype=float)
        if q0.shape == (self.planners[0].arm.n,) and not self.planners[0].arm.within_limits(q0):
            raise PlanningError("the start is outside the joint limits")
        for planner in self.planners:
            found = planner.search(start, goal, scene, self.margin)
            if found.motion is not None:
                return found.motion
            reason = found.reason
        raise PlanningError(reason)


class ContinuationSearch:
    """The lookahead's space-time searches (module docstring).

    Args:
        arm: the robot.
        goal: ``(n,)`` the goal (rad).
        max_joint_speed: rad/s, the replanner's limit.
        params: the lookahead's tunables (horizon, slack, lattice, interval, margin).
        mode: where to search, a ``fallback_mode`` ("sync", "process" or "thread").
        strip: the strip factory the worker is given (unused by this role).

    Counters: ``searches`` (requests made), ``found`` (motions answered).
    """

    def __init__(
        self,
        arm: PlanarArm,
        goal: NDArray,
        max_joint_speed: float,
        params: LookaheadParams,
        mode: str,
        strip: StripFactory,
    ) -> None:
        sweeps = tuple(
            SpaceTimePlanner(arm, max_joint_speed, params.resolution_deg, params.horizon + s)
            for s in params.search_slack
        )
        self.planner = ContinuationPlanner(sweeps, params.margin)
        self.arm, self.goal, self.params, self.mode = arm, goal, params, mode
        planners = {ROLE: self.planner}
        self._planning: Planning = make_planning(planners, arm, mode, strip)
        self._last = -math.inf  # the replanner's clock at the last request (s)
        self.searches = self.found = 0

    @property
    def pending(self) -> bool:
        """A request is outstanding."""
        return self._planning.pending is not None

    def due(self, now: float) -> bool:
        """No request outstanding and ``search_interval`` s since the last (clock ``now``)."""
        return not self.pending and now >= self._last + self.params.search_interval - 1e-9

    def submit(self, q0: NDArray, scene: Scene, now: float) -> None:
        """Ask for a continuation from ``q0`` at snapshot time ``now`` (a sync one is made at
        once and collected by the next :meth:`poll`)."""
        self.searches += 1
        self._last = now
        request = PlanRequest(
            self.searches, ROLE, q0.copy(), self.goal, scene, now, time.perf_counter()
        )
        self._planning.submit(request)

    def poll(self, now: float) -> tuple[PlanRequest, PlanOutcome] | None:
        """The outstanding request and its outcome once usable at snapshot time ``now``."""
        got = self._planning.poll(now)
        if got is not None and got[1].motion is not None:
            self.found += 1
        return got

    def catch_up(self, now: float) -> float:
        """Wait on the wall clock for the outstanding search (as the plan handler's)."""
        return self._planning.catch_up(now)

    def close(self) -> None:
        """Stop the worker (idempotent)."""
        self._planning.close()
