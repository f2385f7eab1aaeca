"""The controllers the campaign compares: a registry by name, and the baseline controllers.

:mod:`~sim.bench.strategies.registry` names every strategy and builds its controllers;
:mod:`~sim.bench.strategies.baselines` holds the controllers that are not the library's
``Replanner`` (open loop, replanning from scratch).
"""

from sim.bench.strategies.baselines import (
    GOAL_TOLERANCE,
    REPLAN_INTERVAL,
    RETRY_INTERVAL,
    OpenLoop,
    ReplanFromScratch,
    StrategyCommand,
    step_along,
)
from sim.bench.strategies.registry import (
    OMPL_REPLAN_INTERVAL,
    OMPL_TIME_LIMIT,
    RELATIVE_COST,
    STRATEGIES,
    Factory,
    available,
    control_interval,
    make_factory,
)

__all__ = [
    "GOAL_TOLERANCE",
    "OMPL_REPLAN_INTERVAL",
    "OMPL_TIME_LIMIT",
    "RELATIVE_COST",
    "REPLAN_INTERVAL",
    "RETRY_INTERVAL",
    "STRATEGIES",
    "Factory",
    "OpenLoop",
    "ReplanFromScratch",
    "StrategyCommand",
    "available",
    "control_interval",
    "make_factory",
    "step_along",
]
