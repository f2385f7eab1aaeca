"""The strip's nodes and the operations that change which nodes there are.

The per-node state (:class:`StripNodes`) is one row per node ``j = 0 .. N-1`` in every array.
Nodes are added and removed by the elastic band's rules (Quinlan & Khatib, "Elastic Bands:
Connecting Path Planning and Control", ICRA 1993), kept by Brock & Khatib's elastic strip (IJRR
2002), with the connection test of :mod:`elastic.strip.bubbles` (time-stamped, moving obstacles):

- attach (:meth:`StripNodes.attach`): the nodes the robot has passed are dropped and the measured
  configuration becomes node 0;
- insertion (:func:`close_gaps`): where neighbours ``j, j+1`` fail the bubble test
  ``D_j + v_max |tau_{j+1} - tau_j| < rho_j + rho_{j+1}``, their midpoint is inserted (times
  averaged), recursively;
- removal (:func:`prune`): node ``j`` is dropped where its neighbours pass the test with the
  overlap ``bubble_overlap (rho_{j-1} + rho_{j+1})`` (eband_local_planner's
  ``min_bubble_overlap``), or where it lies inside a run of three nodes in collision.

A nan clearance counts as collision in every test here.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from elastic.geometry.scene import Scene
from elastic.strip.bubbles import connected, removable
from elastic.strip.evaluate import NodeEvaluator


@dataclass(eq=False)
class StripNodes:
    """The strip's per-node arrays (``N`` nodes, ``n`` joints), changed in place by the update.

    Attributes:
        q: ``(N, n)`` rad, the nodes; node 0 the robot's configuration, node ``N-1`` the goal.
        t: ``(N,)`` s from now at which the robot reaches each node.
        tau: ``(N,)`` s, the prediction times ``min(t, H)``.
        clear: ``(N,)`` length, each node's clearance at its prediction time (nan: not measured).
        alpha: ``(N,)`` the anti-oscillation step factors, in ``[min_step_factor, 1]``.
        prev: ``(N, n)`` each node's force of the previous sweep.
        ref: ``(N, n)`` rad, the posture targets (the initial plan, interpolated on insertion).
        ext: ``(N, n)`` the repulsion at the current nodes, or None (stale, or no obstacles).
    """

    q: NDArray
    t: NDArray
    tau: NDArray
    clear: NDArray
    alpha: NDArray
    prev: NDArray
    ref: NDArray
    ext: NDArray | None = None

    @classmethod
    def from_plan(cls, q: NDArray, ev: NodeEvaluator) -> StripNodes:
        """Nodes on the rows ``q (N, n)`` of a plan: timed, unmeasured, relaxed factors."""
        t, tau = ev.times(q)
        return cls(q, t, tau, np.full(len(q), np.nan), np.ones(len(q)), np.zeros_like(q), q.copy())

    def retime(self, ev: NodeEvaluator) -> None:
        """Time stamps and prediction times of the current nodes."""
        self.t, self.tau = ev.times(self.q)

    def attach(self, q_now: NDArray) -> None:
        """Drop the nodes the robot has passed and make ``q_now (n,)`` node 0.

        With c the node nearest to ``q_now`` (joint-space Euclidean), nodes before c are passed,
        and c too when ``|q_now - q_{c+1}| < |q_c - q_{c+1}|`` (q_now is beyond c toward c+1).
        The old node 0 (the previous measurement) is always replaced; the goal is never dropped.
        The time stamps are stale afterwards (:meth:`retime`).
        """
        q = self.q
        diff = q - q_now
        c = int(np.argmin(np.add.reduce(diff * diff, axis=1)))
        if c < len(q) - 1:
            ahead, seg = q_now - q[c + 1], q[c] - q[c + 1]
            if ahead @ ahead < seg @ seg:
                c += 1
        k = min(max(c, 1), len(q) - 1)
        q = q[k - 1 :].copy()
        q[0] = q_now
        self.q = q
        self.alpha = self.alpha[k - 1 :].copy()
        self.alpha[0] = 1.0
        self.prev = self.prev[k - 1 :].copy()
        self.prev[0] = 0.0
        self.ref = self.ref[k - 1 :].copy()
        self.ref[0] = q_now

    def take(self, keep: NDArray) -> None:
        """Keep the nodes ``keep`` (an ``(N,)`` boolean mask) in every per-node array."""
        self.q, self.t, self.clear = self.q[keep], self.t[keep], self.clear[keep]
        self.tau = self.tau[keep]
        self.alpha, self.prev, self.ref = self.alpha[keep], self.prev[keep], self.ref[keep]
        if self.ext is not None:
            self.ext = self.ext[keep]

    def insert_midpoints(
        self, a: NDArray, tau_m: NDArray, clear_m: NDArray, ext_m: NDArray | None
    ) -> None:
        """Insert the midpoints of the segments ``a -> a + 1`` (``a (M,)`` increasing indices):
        configuration, time stamp, posture target averaged; step factor the smaller of the two;
        no previous force. ``tau_m, clear_m (M,)`` and ``ext_m (M, n)`` (or None) are measured
        on them by the caller."""
        b = a + 1
        self.q = np.insert(self.q, b, 0.5 * (self.q[a] + self.q[b]), axis=0)
        self.t = np.insert(self.t, b, 0.5 * (self.t[a] + self.t[b]))
        self.tau = np.insert(self.tau, b, tau_m)
        self.clear = np.insert(self.clear, b, clear_m)
        self.alpha = np.insert(self.alpha, b, np.minimum(self.alpha[a], self.alpha[b]))
        self.prev = np.insert(self.prev, b, 0.0, axis=0)
        self.ref = np.insert(self.ref, b, 0.5 * (self.ref[a] + self.ref[b]), axis=0)
        if self.ext is not None and ext_m is not None:
            self.ext = np.insert(self.ext, b, ext_m, axis=0)
        else:
            self.ext = None


def close_gaps(ev: NodeEvaluator, nodes: StripNodes, scene: Scene, v_max: float) -> int | None:
    """Insert midpoints (times averaged) into segments failing the bubble test, recursively.

    ``v_max`` (length/s) is the fastest obstacle's speed (0 without prediction). Up to
    ``max_insert_depth`` levels; a segment whose largest joint change is below ``min_split`` is
    not split, nor is one with a node in collision (it cannot pass), nor any segment beyond the
    first node in collision: the strip there cannot be certified until that node clears, and
    splitting it while the obstacle passes would only pile up nodes. Returns the first segment
    still failing, or ``None``.
    """
    p = ev.params
    for depth in range(p.max_insert_depth + 1):
        ok = connected(ev.arm, nodes.q, nodes.tau, nodes.clear, v_max)
        if ok.all():
            return None
        bad = ~(nodes.clear > 0)  # nan counts as collision
        hopeless = bad[:-1] | bad[1:]
        if bad.any():
            hopeless[int(bad.argmax()) :] = True
        long = np.maximum.reduce(np.abs(nodes.q[1:] - nodes.q[:-1]), axis=1) > p.min_split
        split = np.flatnonzero(~ok & ~hopeless & long)
        if split.size == 0 or depth == p.max_insert_depth:
            return int(np.flatnonzero(~ok)[0])
        if len(nodes.q) + split.size > p.max_nodes:
            return int(split[0])
        a, b = split, split + 1
        q_m = 0.5 * (nodes.q[a] + nodes.q[b])
        tau_m = np.minimum(0.5 * (nodes.t[a] + nodes.t[b]), ev.horizon)
        clear_m, ext_m = ev.measure(scene, q_m, tau_m, nodes.ext is not None)
        nodes.insert_midpoints(a, tau_m, clear_m, ext_m)
    return None  # pragma: no cover - the loop returns at depth == max_insert_depth


def prune(ev: NodeEvaluator, nodes: StripNodes, v_max: float) -> bool:
    """Remove the redundant nodes (module docstring); True when any was removed.

    The end nodes stay. Inside a run of three nodes in collision the middle one is of no use.
    """
    drop = removable(ev.arm, nodes.q, nodes.tau, nodes.clear, v_max, ev.params.bubble_overlap)
    bad = ~(nodes.clear > 0)  # nan counts as collision
    drop[1:-1] |= bad[:-2] & bad[1:-1] & bad[2:]
    if not drop.any():
        return False
    nodes.take(~drop)
    return True
