"""Looking ahead: certified continuations over a horizon among predicted obstacles.

A *continuation* is a timed motion from the current state that stays clear of the obstacles as
predicted, each inflated by a margin that grows with the look-ahead time, and that ends at the
goal or holds a configuration that stays clear until the horizon (Fraichard & Asama,
"Inevitable collision states", 2004; Schouwenaars et al., "Receding horizon path planning with
implicit safety guarantees", ACC 2004). This package holds its parts:

- :class:`Margin` and :func:`inflated_scene` (:mod:`.margin`): δ(τ) = ε + min(2 v τ, a τ²/2);
- :class:`TimedMotion` (:mod:`.timed`): the continuation's value type;
- :func:`certify_continuation` (:mod:`.check`): the dense check, every tick;
- :class:`SpaceTimePlanner` (:mod:`.planner`, :mod:`.sweep`): the (q, t) reachability sweep for
  up to three joints, in the plan worker.

The compiled kernels (numba, :mod:`elastic._jit`) are compiled on first use; :func:`warm_up`
does it ahead.
"""

from __future__ import annotations

import threading

from elastic.spacetime.check import ContinuationCheck, certify_continuation
from elastic.spacetime.margin import Margin, column_margins, inflated_scene
from elastic.spacetime.planner import SpaceTimePlanner, SweepResult
from elastic.spacetime.timed import TimedMotion

_WARM = threading.Event()


def warm_up() -> None:
    """Compile (or load from numba's disk cache) the check's and the sweep's kernels now, once per
    process, at the specialisations the planner and the check call. A no-op on the numpy path."""
    from elastic import Circle, PlanarArm, Polygon, Scene, _jit

    if _WARM.is_set() or not _jit.compiled():
        return
    _WARM.set()
    arm = PlanarArm((10.0, 7.0))
    scene = Scene([Circle((-8.0, 8.0), 1.0), Polygon([(5, 5), (7, 5), (7, 7)], (0.5, 0.0))])
    planner = SpaceTimePlanner(arm, 1.0, resolution_deg=10.0, horizon=0.5)
    planner.search((0.0, 0.0), (0.2, 0.1), scene)


__all__ = [
    "ContinuationCheck",
    "Margin",
    "SpaceTimePlanner",
    "SweepResult",
    "TimedMotion",
    "certify_continuation",
    "column_margins",
    "inflated_scene",
    "warm_up",
]
