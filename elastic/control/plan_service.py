"""Start a plan service: in the tick, or in a worker beside it, its planners warmed first."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from elastic.control.plan_worker import ProcessWorker, ThreadWorker
from elastic.control.planning import AsyncPlanning, Planning, StripFactory, SyncPlanning
from elastic.control.warm import warm_planners
from elastic.geometry.arm import PlanarArm

__all__ = ["make_planning"]


def make_planning(
    planners: Mapping[str, Any], arm: PlanarArm, mode: str, strip: StripFactory
) -> Planning:
    """The plan service of a ``fallback_mode``: "sync" in the tick, "process" or "thread" in a
    worker of that kind beside it; its planners warmed first (:func:`warm_planners`, with the
    strip check for a worker, which builds the strip where it plans)."""
    if mode == "sync":
        warm_planners(planners, arm)
        return SyncPlanning(planners, arm)
    warm_planners(planners, arm, strip)
    worker = ThreadWorker if mode == "thread" else ProcessWorker
    return AsyncPlanning(worker(planners, arm, strip))
