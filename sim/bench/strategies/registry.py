"""The strategies the campaign compares, by name, each with its controller factory.

A *controller factory* ``factory(arm, goal, config) -> controller`` builds the controller of one
leg of an episode (:func:`sim.episode.run_episode` calls it at the start of every leg;
``config`` is a :class:`sim.episode.EpisodeConfig`, of which ``resolution_deg``,
``max_joint_speed`` and ``seed`` are used).

Strategies (:data:`STRATEGIES`):

- ``elastic``: :class:`~elastic.control.replanner.Replanner` with the Bezier planner for the first
plan and
  the :class:`~elastic.planners.global_planner.GlobalPlanner` as fallback, default settings (ours).
- ``elastic-myopic``: the same with ``lookahead=None``: every step certified for one tick only,
  no certified continuation (the controller before the lookahead; the baseline of its gain).
- ``elastic-no-fallback``: the same without fallback (a broken strip leaves the arm in safe mode).
- ``elastic-no-prediction``: the same with ``StripParams.predict = False`` (nodes checked against
  the current snapshot only).
- ``open-loop``: :class:`~sim.bench.strategies.baselines.OpenLoop` with the Bezier planner.
- ``replan-global``: :class:`~sim.bench.strategies.baselines.ReplanFromScratch` with the
  GlobalPlanner every :data:`REPLAN_INTERVAL` s (20 Hz).
- ``replan-ompl``: the same with OMPL RRT-Connect
(:class:`~elastic.planners.ompl_planner.OmplPlanner`
  with its fastest honest check, ``motion_check="certified"``: the closed-form clearance and the
  bubble certificate of :mod:`elastic.planners.ompl_check`), OMPL's path simplification,
  ``time_limit``
  :data:`OMPL_TIME_LIMIT`, seeded with the episode seed) every :data:`OMPL_REPLAN_INTERVAL` s
  (10 Hz). Only when ``ompl`` imports (:func:`available`). Unsimplified RRT-Connect paths
  wander, and re-planned every 0.1 s with the same seed they led the arm the same wrong way
  every time: with simplification the plans are near-shortest and consecutive plans agree, as
  a user of OMPL would run it.
- ``mppi``: :class:`~sim.bench.strategies.mppi.Mppi`, sampling-based model-predictive control
  over joint velocities with the strip's obstacle prediction, default
  :class:`~sim.bench.strategies.mppi.MppiParams`, its noise seeded with the episode seed.
- ``oracle``: the ceiling (:mod:`sim.bench.oracle`): it knows the obstacles' future and replays
  the earliest padded witness of a reachability sweep over the joint lattice; its factory is a
  :class:`~sim.bench.oracle.OracleFactory` (one per episode), whose ``record_fields`` add the
  oracle's verdict to the episode's record.
- ``fabrics``: optimization fabrics, the ``fabrics`` package from PyPI
  (:mod:`~sim.bench.strategies.fabrics_peer`), in a worker process in its own venv; only when
  that venv exists (:func:`available`; ``python -m sim.bench.strategies.fabrics_setup`` makes it).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from numpy.typing import NDArray

from bezier.planner import BezierPlanner
from elastic.errors import UnknownOptionError
from elastic.geometry.arm import PlanarArm
from elastic.planners.global_planner import GlobalPlanner
from sim.bench.strategies.baselines import REPLAN_INTERVAL, OpenLoop, ReplanFromScratch
from sim.bench.strategies.mppi import Mppi, MppiParams
from sim.episode import elastic_controller

STRATEGIES: tuple[str, ...] = (
    "elastic",
    "elastic-myopic",
    "elastic-no-fallback",
    "elastic-no-prediction",
    "open-loop",
    "replan-global",
    "replan-ompl",
    "mppi",
    "oracle",
    "fabrics",
)
OMPL_REPLAN_INTERVAL = 0.1  # s between OMPL plans of replan-ompl (10 Hz)
OMPL_TIME_LIMIT = 0.1  # s, OMPL's solve budget per plan: the replanning period
RELATIVE_COST: dict[str, float] = {
    "replan-ompl": 20.0,
    "replan-global": 3.0,
    "open-loop": 0.3,
    "oracle": 1.5,
    "fabrics": 3.0,
}
"""Wall cost of an episode relative to ``elastic`` (1), so the campaign starts the long ones first
(results do not depend on it)."""

Factory = Callable[[PlanarArm, NDArray, Any], Any]


def _check(name: str) -> None:
    if name not in STRATEGIES:
        raise UnknownOptionError("strategy", name, STRATEGIES)


def available(name: str) -> str | None:
    """None when strategy ``name`` can run here, else why not (e.g. ompl missing).

    Raises:
        UnknownOptionError: ``name`` is not one of :data:`STRATEGIES`.
    """
    _check(name)
    if name == "replan-ompl":
        try:
            from elastic.planners.ompl_planner import import_ompl

            import_ompl()
        except ImportError as exc:
            return str(exc)
    if name == "fabrics":
        from sim.bench.strategies.fabrics_client import unavailable

        return unavailable()
    return None


def control_interval(name: str) -> float | None:
    """Seconds between plans of a replanning baseline, None for the per-tick strategies."""
    return {"replan-global": REPLAN_INTERVAL, "replan-ompl": OMPL_REPLAN_INTERVAL}.get(name)


def _replan_ompl(arm: PlanarArm, goal: NDArray, res: float, speed: float, seed: int) -> Any:
    from elastic.planners.ompl_planner import OmplPlanner

    ompl = OmplPlanner(
        arm, res, time_limit=OMPL_TIME_LIMIT, simplify=True, seed=seed, motion_check="certified"
    )
    return ReplanFromScratch(arm, goal, ompl, speed, OMPL_REPLAN_INTERVAL)


def make_factory(name: str) -> Factory:
    """The controller factory ``factory(arm, goal, config)`` of strategy ``name``.

    Raises:
        UnknownOptionError: an unknown strategy.
        OmplUnavailableError: ``replan-ompl`` without ompl (check :func:`available` first).
    """
    _check(name)
    if name == "replan-ompl":
        from elastic.planners.ompl_planner import import_ompl

        import_ompl()
    if name == "oracle":
        from sim.bench.oracle import OracleFactory

        return OracleFactory()
    if name == "fabrics":
        from sim.bench.strategies.fabrics_peer import fabrics_factory

        fabrics = fabrics_factory()
        fabrics.__name__ = "factory_fabrics"
        return fabrics

    def factory(arm: PlanarArm, goal: NDArray, config: Any) -> Any:
        res, speed = float(config.resolution_deg), float(config.max_joint_speed)
        if name.startswith("elastic"):
            return elastic_controller(
                arm,
                goal,
                config,
                fallback=name != "elastic-no-fallback",
                predict=name != "elastic-no-prediction",
                lookahead=name != "elastic-myopic",
            )
        if name == "open-loop":
            return OpenLoop(arm, goal, BezierPlanner(arm, res), speed)
        if name == "mppi":
            return Mppi(arm, goal, MppiParams(max_joint_speed=speed), seed=int(config.seed))
        if name == "replan-global":
            return ReplanFromScratch(arm, goal, GlobalPlanner(arm, res), speed, REPLAN_INTERVAL)
        return _replan_ompl(arm, goal, res, speed, int(config.seed))

    factory.__name__ = f"factory_{name.replace('-', '_')}"
    return factory
