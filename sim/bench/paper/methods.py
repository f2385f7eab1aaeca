"""The planners the paper benchmark compares, each built afresh for every timed run.

bezier        BezierPlanner(variant="improved"), ours (the default)
bezier_paper  BezierPlanner(variant="paper"), the paper's control-point placement
global_paper  GlobalPlanner(method="paper", wrap=True): full C-space grid, then the straight
              candidates, on the paper's torus (the four ways around it; a plan may end a turn
              from the goal, as the paper's did: the only method here that may)
global        GlobalPlanner(method="auto"), ours (the default)
ompl          OmplPlanner RRT-Connect: set-up + solve + simplify, its fastest honest check
              (elastic.planners.ompl_check: closed-form state callback, bubble certificate per
              motion)
ompl_bitstar  the same with BIT*, stopped at its first solution: faster where the straight line
              is free, since its first candidate edge is start -> goal (python -m sim.bench.ompl
              compares OMPL's checks and planners)
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from bezier import paper
from bezier.planner import BezierPlanner
from elastic.planners.global_planner import GlobalPlanner

METHODS: tuple[str, ...] = (
    "bezier",
    "bezier_paper",
    "global_paper",
    "global",
    "ompl",
    "ompl_bitstar",
)
OMPL_METHODS: tuple[str, ...] = ("ompl", "ompl_bitstar")
WRAPPING: frozenset[str] = frozenset({"global_paper"})  # plan on the torus: end at goal + 2 pi k
LABELS: dict[str, str] = {
    "bezier": "Bezier (ours)",
    "bezier_paper": "Bezier (paper variant)",
    "global_paper": "global (paper method)",
    "global": "global (ours, auto)",
    "ompl": "OMPL RRTConnect",
    "ompl_bitstar": "OMPL BIT*, first solution",
}

PlannerFactory = Callable[[float, int], Any]
"""``(resolution_deg, repeat) -> planner`` with ``.plan(start, goal, scene)``."""


def factories(ompl_time_limit: float) -> dict[str, PlannerFactory]:
    """``method -> factory`` for :data:`METHODS`; OMPL (seeded with ``repeat``) only when
    ``ompl_time_limit > 0`` (its solve budget, s)."""
    arm = paper.ARM

    def ompl(planner: str) -> PlannerFactory:
        from elastic.planners.ompl_planner import OmplPlanner

        return lambda res, rep: OmplPlanner(
            arm, res, planner=planner, time_limit=ompl_time_limit, seed=rep
        )

    out: dict[str, PlannerFactory] = {
        "bezier": lambda res, rep: BezierPlanner(arm, res),
        "bezier_paper": lambda res, rep: BezierPlanner(arm, res, variant="paper"),
        "global_paper": lambda res, rep: GlobalPlanner(arm, res, method="paper", wrap=True),
        "global": lambda res, rep: GlobalPlanner(arm, res),
    }
    if ompl_time_limit > 0:
        out["ompl"] = ompl("RRTConnect")
        out["ompl_bitstar"] = ompl("BITstar")
    return out
