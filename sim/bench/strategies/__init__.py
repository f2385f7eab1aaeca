"""The controllers the campaign compares: a registry by name, and the baseline controllers.

:mod:`~sim.bench.strategies.registry` names every strategy and builds its controllers;
:mod:`~sim.bench.strategies.baselines` holds the controllers that are not the library's
``Replanner`` (open loop, replanning from scratch); :mod:`~sim.bench.strategies.base` the base
class of those, of MPPI's, fabrics' and the oracle's player (the goal test, input checks,
counters, the command).
"""

from sim.bench.strategies.base import GOAL_TOLERANCE, StrategyCommand, StrategyController
from sim.bench.strategies.baselines import (
    REPLAN_INTERVAL,
    RETRY_INTERVAL,
    OpenLoop,
    ReplanFromScratch,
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
    "StrategyController",
    "available",
    "control_interval",
    "make_factory",
    "step_along",
]
