"""The verdict on a strip after its update: ok, blocked ahead, or broken (and why).

``ok`` exactly when node 0 is ``q_now``, the last node is the goal and every node and segment
passes the certificate test of :func:`elastic.planners.certify.certify_path` at the nodes'
prediction times ``tau_j`` (node ``rho_j > 0``; segment ``D_j + v_max |tau_{j+1} - tau_j| <
rho_j + rho_{j+1}``, :mod:`elastic.strip.bubbles`). Brock & Khatib (IJRR 2002) hand a strip that
cannot be kept free back to the planner; the reasons here are those of their elastic band
(Quinlan & Khatib, ICRA 1993) and of eband_local_planner ("Could not close gaps in band"), in
:mod:`elastic.strip.status`, plus :data:`~elastic.strip.status.BLOCKED_AHEAD`: in collision only
with the *predicted* obstacles while everything before it is certified (the strip keeps
deforming and the robot may follow the certified prefix). A nan clearance counts as collision.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from elastic.geometry.scene import Scene
from elastic.strip.bubbles import connected
from elastic.strip.evaluate import NodeEvaluator
from elastic.strip.nodes import StripNodes
from elastic.strip.status import (
    BLOCKED_AHEAD,
    BROKEN_ATTACH,
    BROKEN_COLLISION,
    BROKEN_CONVERGENCE,
    BROKEN_GAP,
    BROKEN_GOAL,
    StripStatus,
)


class Judge:
    """Judges a strip update after update; keeps what the verdict depends on across updates.

    Attributes:
        prefix: how many leading nodes form a certified path after the last verdict (N when ok).
        blocked: s the strip has been blocked ahead without a break (``blocked_timeout``).
        stall: consecutive updates with the minimum clearance below ``safety_margin`` and
            decreasing (``stall_updates``).
    """

    def __init__(self) -> None:
        self.prefix = 0
        self.blocked = 0.0
        self.stall = 0
        self._last_min = np.inf

    def __call__(
        self,
        ev: NodeEvaluator,
        nodes: StripNodes,
        goal: NDArray,
        scene: Scene,
        q_now: NDArray,
        v_max: float,
        dt: float,
    ) -> StripStatus:
        """The status of the final state of an update; ``ok`` exactly when the certificate test
        passes (module docstring).

        Args:
            ev, nodes: the strip's setting and its nodes, measured at their prediction times.
            goal: ``(n,)`` the goal (rad).
            scene: the obstacles of the update.
            q_now: ``(n,)`` the measured configuration (rad).
            v_max: the fastest obstacle's speed (length/s; 0 without prediction).
            dt: s since the previous update (counts toward ``blocked_timeout``).

        Broken (in this order): the goal in collision within the horizon or now; node 0 in
        collision; an interior node in collision now (not only predicted); a gap before the first
        node in collision that fails on the current snapshot too. Otherwise the first failing node
        or gap, blocked only by prediction, is :data:`BLOCKED_AHEAD` (until
        ``blocked_timeout``), and a strip squeezed for ``stall_updates`` updates does not
        converge.
        """
        p, arm = ev.params, ev.arm
        q, clear, n_nodes = nodes.q, nodes.clear, len(nodes.q)
        min_c = float(clear.min())
        seg_ok = connected(arm, q, nodes.tau, clear, v_max)
        bad = ~(clear > 0)  # nan counts as collision
        fail = bad.copy()
        fail[1:] |= ~seg_ok
        self.prefix = int(fail.argmax()) if fail.any() else n_nodes

        def broken(reason: str, node: int) -> StripStatus:
            self.blocked = 0.0
            return StripStatus(False, reason, node, min_c, n_nodes)

        def now_colliding(idx: NDArray) -> NDArray:
            """The nodes ``idx`` in collision with the current snapshot (not only predicted)."""
            if not p.predict:
                return idx
            return idx[~(scene.clearance(arm, q[idx]) > 0)]

        last = n_nodes - 1
        if bad[last] and (nodes.t[last] <= ev.horizon or now_colliding(np.array([last])).size):
            return broken(BROKEN_GOAL, last)
        if bad[0]:
            return broken(BROKEN_ATTACH, 0)
        interior = np.flatnonzero(bad[1:-1]) + 1
        colliding = now_colliding(interior) if interior.size else interior
        if colliding.size:
            return broken(BROKEN_COLLISION, int(colliding[0]))
        k = self.prefix
        if k < n_nodes and not bad[k] and not gap_predicted(ev, q, scene, k - 1):
            return broken(BROKEN_ATTACH if k == 1 else BROKEN_GAP, k - 1)
        if k < n_nodes:  # node k, or the segment to it, is blocked by the predicted obstacles
            self.blocked += dt
            if p.blocked_timeout and self.blocked > p.blocked_timeout:  # stays broken
                return StripStatus(False, BROKEN_CONVERGENCE, k, min_c, n_nodes)
            return StripStatus(False, BLOCKED_AHEAD, k, min_c, n_nodes)
        self.blocked = 0.0
        worse = min_c < p.safety_margin and min_c < self._last_min
        self.stall = self.stall + 1 if worse else 0
        self._last_min = min_c
        if p.stall_updates and self.stall >= p.stall_updates:
            return broken(BROKEN_CONVERGENCE, int(np.argmin(clear)))
        ends = bool(np.array_equal(q[0], q_now) and np.array_equal(q[-1], goal))
        if not ends:  # the construction of the update guarantees it
            return broken(BROKEN_GAP, 0)
        return StripStatus(True, None, None, min_c, n_nodes)


def gap_predicted(ev: NodeEvaluator, q: NDArray, scene: Scene, j: int) -> bool:
    """Segment ``j`` of nodes ``q (N, n)`` fails the bubble test only by prediction: it passes
    on the snapshot.

    The static test ``D_j < rho_j(0) + rho_{j+1}(0)`` with both clearances measured on the
    current obstacles (always False without ``params.predict``).
    """
    if not ev.params.predict:
        return False
    pair = q[j : j + 2]
    rho = scene.clearance(ev.arm, pair)
    return bool(connected(ev.arm, pair, np.zeros(2), rho, 0.0)[0] and rho.min() > 0)
