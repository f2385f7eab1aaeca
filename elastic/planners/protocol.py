"""What the replanning loop asks of a planner: ``plan(start, goal, scene) -> Trajectory``.

The :class:`~elastic.control.replanner.Replanner` takes its initial planner and its fallback as
arguments, so the core stays independent of any one method: ``GlobalPlanner``, ``OmplPlanner``,
``bezier.BezierPlanner`` and the campaign's peers all satisfy this protocol structurally.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from numpy.typing import NDArray

from elastic.geometry.scene import Scene
from elastic.planners.trajectory import Trajectory

__all__ = ["Planner"]


@runtime_checkable
class Planner(Protocol):
    """A planner for one arm (fixed at construction).

    ``plan(start (n,), goal (n,), scene) -> Trajectory`` returns rows ``(N, n)`` from ``start``
    to ``goal`` (equal modulo 2 pi), the arm collision-free on the whole piecewise-linear
    joint-space path between them (not only at the rows), or raises
    :class:`~elastic.errors.PlanningError` (and :class:`~elastic.errors.InputError` for bad
    input). It never returns a trajectory that collides; a NaN counts as a collision.
    """

    def plan(self, start: NDArray, goal: NDArray, scene: Scene) -> Trajectory:
        """Rows from ``start`` to ``goal`` (``(n,)`` float arrays, rad; a planner may accept any
        array-like) among ``scene``'s obstacles."""
        ...
