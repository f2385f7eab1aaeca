"""Looking ahead: certified continuations over a horizon among predicted obstacles.

A *continuation* is a timed motion from the current state that stays clear of the obstacles as
predicted, each inflated by a margin that grows with the look-ahead time, and that ends at the
goal or holds a configuration that stays clear until the horizon (Fraichard & Asama,
"Inevitable collision states", 2004; Schouwenaars et al., "Receding horizon path planning with
implicit safety guarantees", ACC 2004). This package holds its parts:

- :class:`Margin` and :func:`inflated_scene` (:mod:`.margin`): δ(τ) = ε + min(2 v τ, a τ²/2);
- :class:`TimedMotion` (:mod:`.timed`): the continuation's value type;
- :class:`LookaheadParams` (:mod:`.params`): the Replanner's ``lookahead=`` tunables;
- :func:`certify_continuation` (:mod:`.check`): the dense check, every tick;
- :class:`SpaceTimePlanner` (:mod:`.planner`, :mod:`.sweep`): the (q, t) reachability sweep for
  up to three joints, in the plan worker.

The compiled kernels (numba, :mod:`elastic.jit`) are compiled on first use; :func:`warm_up`
does it ahead.
"""

from __future__ import annotations

from elastic.spacetime.check import ContinuationCheck, certify_continuation
from elastic.spacetime.margin import Margin, column_margins, inflated_scene
from elastic.spacetime.params import DEFAULT_MARGIN, LookaheadParams
from elastic.spacetime.planner import SpaceTimePlanner, SweepResult, warm_up
from elastic.spacetime.timed import TimedMotion

__all__ = [
    "DEFAULT_MARGIN",
    "ContinuationCheck",
    "LookaheadParams",
    "Margin",
    "SpaceTimePlanner",
    "SweepResult",
    "TimedMotion",
    "certify_continuation",
    "column_margins",
    "inflated_scene",
    "warm_up",
]
