"""The elastic strip: a time-stamped joint-space path that deforms away from moving obstacles.

Brock & Khatib, "Elastic Strips", IJRR 2002, on the elastic band of Quinlan & Khatib, ICRA 1993;
see ``/work/shared/design/ELASTIC_STRIPS.md``. One :meth:`ElasticStrip.update` per control tick:

1. attach: drop the nodes the robot has passed, make the measured ``q_now`` node 0;
2. time stamps ``t_j`` from the joint speed limit (:func:`elastic.bubbles.node_times`); every node
   is checked against the obstacles predicted at its own time (``c + v t_j``) when
   ``params.predict``;
3. close gaps: insert midpoints where neighbours fail the bubble test (:mod:`elastic.bubbles`);
4. ``sweeps`` deformation sweeps on the interior nodes (forces in :mod:`elastic.forces`); a move is
   kept only if the node's clearance stays above ``safety_margin`` or does not decrease; redundant
   nodes are removed (eband's overlap test);
5. re-evaluate exactly, close gaps again, judge: ``ok`` only when node 0 is ``q_now``, the last
   node is the goal and every node and segment passes the test of
   :func:`elastic.certify.certify_path` (so ``certify_path(arm, scene, configs, times).ok``).

Every sweep makes one batched ``Scene.distances`` call for all nodes.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from elastic._validate import as_config, positive
from elastic.arm import PlanarArm
from elastic.bubbles import connected, node_times, removable
from elastic.certify import certify_path
from elastic.errors import InputError, UnknownOptionError
from elastic.forces import (
    contraction,
    external_torques,
    repulsion_magnitude,
    repulsion_workspace,
    suppress_tangential,
)
from elastic.scene import LinkDistances, Scene
from elastic.trajectory import Trajectory

BROKEN_COLLISION = "node in collision"
BROKEN_GAP = "gap cannot be closed"
BROKEN_GOAL = "goal in collision"
BROKEN_ATTACH = "current configuration cannot be attached"
BROKEN_CONVERGENCE = "no convergence"
BROKEN_REASONS = (BROKEN_COLLISION, BROKEN_GAP, BROKEN_GOAL, BROKEN_ATTACH, BROKEN_CONVERGENCE)

_STEP_GROWTH = 1.25  # a node's step factor recovers by this per sweep without force reversal
_MIN_STEP = 1.0 / 64


@dataclass(frozen=True)
class StripParams:
    """Tunables of the elastic strip, validated on construction (:class:`InputError`).

    Attributes:
        influence_distance: d0 (length units, > 0): obstacles farther than this exert no force.
        repulsion_gain: k_r (rad per length^2, >= 0): ``Gamma = k_r J^T (d0 - d) n``.
        contraction_gain: k_c (>= 0, dimensionless): ``k_c (q_{j-1} + q_{j+1} - 2 q_j)``; 0.5
            would move a node onto its neighbours' midpoint in one step.
        posture_gain: k_p (>= 0): ``-k_p (q_j - q_j^ref)``, the pull toward the initial plan.
        max_step: rad (> 0), largest joint change of one node per sweep (max-norm clamp).
        sweeps: deformation sweeps per update (>= 0).
        safety_margin: length units (>= 0): a move that ends closer than this to an obstacle is
            accepted only if it does not reduce the node's clearance.
        bubble_overlap: in (0, 1]: node j is removed when its neighbours pass the bubble test with
            ``overlap * (rho_{j-1} + rho_{j+1})`` (eband's ``min_bubble_overlap``).
        max_nodes: cap on the number of nodes (>= 2); insertion beyond it breaks the strip.
        max_joint_speed: rad/s (> 0), to time-stamp the nodes.
        predict: check each node against the obstacles predicted at its time stamp (and grow the
            bubble test by the obstacles' travel); ``False`` uses the current snapshot only.
        max_insert_depth: bisection levels per gap and update (>= 1).
        stall_updates: consecutive updates (>= 0; 0 disables) in which the strip's minimum
            clearance is below ``safety_margin`` and decreasing before the strip is reported as
            not converging.
    """

    influence_distance: float = 3.0
    repulsion_gain: float = 0.02
    contraction_gain: float = 0.2
    posture_gain: float = 0.0
    max_step: float = 0.05
    sweeps: int = 2
    safety_margin: float = 0.5
    bubble_overlap: float = 0.7
    max_nodes: int = 200
    max_joint_speed: float = 1.0
    predict: bool = True
    max_insert_depth: int = 6
    stall_updates: int = 50

    def __post_init__(self) -> None:
        positive(self.influence_distance, "influence_distance")
        for name in ("repulsion_gain", "contraction_gain", "posture_gain", "safety_margin"):
            positive(getattr(self, name), name, allow_zero=True)
        positive(self.max_step, "max_step")
        positive(self.max_joint_speed, "max_joint_speed")
        overlap = positive(self.bubble_overlap, "bubble_overlap")
        if overlap > 1:
            raise InputError(f"bubble_overlap must be in (0, 1], got {self.bubble_overlap!r}")
        for name, low in (("sweeps", 0), ("max_nodes", 2), ("max_insert_depth", 1)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
                raise InputError(f"{name} must be an integer >= {low}, got {value!r}")
        value = self.stall_updates
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
            raise InputError(f"stall_updates must be an integer >= 0, got {value!r}")
        if not isinstance(self.predict, (bool, np.bool_)):
            raise InputError(f"predict must be a bool, got {self.predict!r}")


@dataclass(frozen=True)
class StripStatus:
    """The verdict of one update.

    Attributes:
        ok: the strip connects ``q_now`` to the goal through certified free space.
        reason: ``None`` when ok, else one of :data:`BROKEN_REASONS` (``None`` before the first
            update).
        node: index of the offending node (for a gap, the segment's first node), or ``None``.
        min_clearance: smallest node clearance (length units; ``inf`` with no obstacles).
        nodes: number of nodes.
    """

    ok: bool
    reason: str | None
    node: int | None
    min_clearance: float
    nodes: int


class ElasticStrip:
    """A time-stamped path from the robot's configuration to the goal, deformed every tick.

    Args:
        arm: the robot.
        trajectory: the initial plan; ``trajectory.start`` is the current configuration and
            ``trajectory.end`` the goal. At most ``params.max_nodes`` rows.
        params: the tunables (defaults :class:`StripParams`).
        **overrides: fields of :class:`StripParams` replacing those of ``params``.

    Attributes (read-only views, for recorders): ``configs (N, n)``, ``times (N,)`` s from now at
    which the robot reaches each node, ``goal (n,)``, ``status``, ``clearance (N,)`` at the nodes'
    times, ``forces``/``external_forces (N, n)``, ``bubbles (N,)``, ``references (N, n)`` (the
    posture targets).
    """

    def __init__(
        self,
        arm: PlanarArm,
        trajectory: Trajectory,
        params: StripParams | None = None,
        **overrides: Any,
    ) -> None:
        if not isinstance(arm, PlanarArm):
            raise InputError(f"arm must be a PlanarArm, got {type(arm).__name__}")
        if not isinstance(trajectory, Trajectory):
            raise InputError(f"trajectory must be a Trajectory, got {type(trajectory).__name__}")
        base = StripParams() if params is None else params
        if not isinstance(base, StripParams):
            raise InputError(f"params must be a StripParams, got {type(base).__name__}")
        valid = [f.name for f in dataclasses.fields(StripParams)]
        for key in overrides:
            if key not in valid:
                raise UnknownOptionError("strip parameter", key, valid)
        self.params = dataclasses.replace(base, **overrides) if overrides else base
        self.arm = arm
        q = np.array(trajectory.configs, dtype=float)
        if q.shape[1] != arm.n:
            raise InputError(f"trajectory has {q.shape[1]} joints, the arm has {arm.n}")
        if len(q) > self.params.max_nodes:
            raise InputError(f"trajectory has {len(q)} rows, max_nodes is {self.params.max_nodes}")
        if len(q) == 1:
            q = np.vstack((q, q))
        self._goal = q[-1].copy()
        self._goal.setflags(write=False)
        self._q = q
        self._alpha = np.ones(len(q))  # per-node step factor (anti-oscillation)
        self._prev = np.zeros_like(q)  # per-node force of the previous sweep
        self._ref = q.copy()  # posture targets
        self._t = node_times(q, self.params.max_joint_speed)
        self._d: LinkDistances | None = None
        self._clear = np.full(len(q), np.nan)
        self._stall = 0
        self._last_min = np.inf
        self._v_max_last = 0.0
        self._status = StripStatus(False, None, None, float("nan"), len(q))

    # ----------------------------------------------------------------------------- read access
    @property
    def configs(self) -> NDArray:
        """``(N, n)`` the nodes, node 0 the robot's configuration at the last update."""
        return self._q

    @property
    def times(self) -> NDArray:
        """``(N,)`` s from the last update at which the robot reaches each node."""
        return self._t

    @property
    def goal(self) -> NDArray:
        """``(n,)`` the goal configuration (the last node, never moved)."""
        return self._goal

    @property
    def status(self) -> StripStatus:
        """The verdict of the last update."""
        return self._status

    @property
    def clearance(self) -> NDArray:
        """``(N,)`` each node's clearance against the obstacles predicted at its time."""
        return self._clear

    @property
    def references(self) -> NDArray:
        """``(N, n)`` each node's posture target (interpolated on insertion)."""
        return self._ref

    @property
    def external_forces(self) -> NDArray:
        """``(N, n)`` the repulsion ``sum_p J_p^T F_p`` on each current node (0 before update)."""
        if self._d is None:
            return np.zeros_like(self._q)
        p = self.params
        return external_torques(self.arm, self._q, self._d, p.influence_distance, p.repulsion_gain)

    @property
    def forces(self) -> NDArray:
        """``(N, n)`` total force (external + contraction + posture, tangent removed) per node.

        Zero on the fixed end nodes; it is the force the next sweep would apply.
        """
        out = np.zeros_like(self._q)
        if len(self._q) > 2:
            out[1:-1] = self._interior_force(self.external_forces)
        return out

    @property
    def bubbles(self) -> NDArray:
        """``(N,)``: rho_j shrunk by the obstacles' travel to the neighbouring time stamps.

        ``rho_j - v_max max(|t_j - t_{j-1}|, |t_{j+1} - t_j|) / 2``: two neighbours whose bubble
        bound ``D_j`` is below the sum of their bubbles pass the connection test.
        """
        v_max = self._v_max_last
        gaps = np.abs(np.diff(self._t))
        half = 0.5 * np.maximum(np.append(gaps, 0.0), np.insert(gaps, 0, 0.0))
        return self._clear - v_max * half

    def workspace_forces(self) -> tuple[NDArray, NDArray]:
        """``(points (K, 2), vectors (K, 2))``: the repulsive forces on the current nodes' links.

        One control point per (node, link, obstacle) within the influence distance: the witness
        point on the link and ``k_r (d0 - d) n``.
        """
        if self._d is None:
            return np.zeros((0, 2)), np.zeros((0, 2))
        p = self.params
        active = repulsion_magnitude(self._d.distance, p.influence_distance, p.repulsion_gain) > 0
        vectors = repulsion_workspace(self._d, p.influence_distance, p.repulsion_gain)
        return self._d.point_link[active], vectors[active]

    def path_certified(self, scene: Scene) -> bool:
        """``certify_path`` on the nodes and their times (static check when not ``predict``)."""
        times = self._t if self.params.predict else None
        return bool(certify_path(self.arm, scene, self._q, times).ok)

    # ----------------------------------------------------------------------------- the update
    def update(self, scene: Scene, q_now: ArrayLike, dt: float) -> StripStatus:
        """Attach ``q_now``, deform the strip against ``scene`` and judge it.

        Args:
            scene: the obstacles now (velocities used for prediction).
            q_now: ``(n,)`` the measured configuration.
            dt: s (>= 0) since the previous update (bookkeeping only: progress is read from
                ``q_now``).

        Returns:
            The :class:`StripStatus`, also kept in :attr:`status`.
        """
        if not isinstance(scene, Scene):
            raise InputError(f"scene must be a Scene, got {type(scene).__name__}")
        q_now = as_config(q_now, self.arm.n, "q_now")
        positive(dt, "dt", allow_zero=True)
        p = self.params
        v_max = scene.max_speed if p.predict else 0.0
        self._v_max_last = v_max
        self._attach(q_now)
        self._t = node_times(self._q, p.max_joint_speed)
        self._d, self._clear = self._evaluate(scene, self._q, self._t)
        self._close_gaps(scene, v_max)
        exact = True
        for sweep in range(p.sweeps):
            exact = self._sweep(scene, v_max, remove=sweep < p.sweeps - 1)
        if not exact:
            self._t = node_times(self._q, p.max_joint_speed)
            self._d, self._clear = self._evaluate(scene, self._q, self._t)
        gap = self._close_gaps(scene, v_max)
        self._status = self._judge(q_now, gap, v_max)
        return self._status

    def _evaluate(self, scene: Scene, q: NDArray, t: NDArray) -> tuple[LinkDistances, NDArray]:
        """Distances ``(N, n, M)`` of nodes ``q (N, n)`` at times ``t`` and clearances ``(N,)``."""
        d = scene.distances(self.arm, q, t if self.params.predict else None)
        if d.distance.shape[-1] == 0:
            return d, np.full(len(q), np.inf)
        return d, d.distance.min(axis=(-2, -1))

    def _attach(self, q_now: NDArray) -> None:
        """Drop the nodes the robot has passed and make ``q_now`` node 0.

        With c the node nearest to ``q_now`` (joint-space Euclidean), nodes before c are passed,
        and c too when ``|q_now - q_{c+1}| < |q_c - q_{c+1}|`` (q_now is beyond c toward c+1).
        The old node 0 (the previous measurement) is always replaced; the goal is never dropped.
        """
        q = self._q
        c = int(np.argmin(np.linalg.norm(q - q_now, axis=1)))
        if c < len(q) - 1 and np.linalg.norm(q_now - q[c + 1]) < np.linalg.norm(q[c] - q[c + 1]):
            c += 1
        keep = slice(min(max(c, 1), len(q) - 1), None)
        self._q = np.vstack((q_now, q[keep]))
        self._alpha = np.concatenate(([1.0], self._alpha[keep]))
        self._prev = np.vstack((np.zeros_like(q_now), self._prev[keep]))
        self._ref = np.vstack((q_now, self._ref[keep]))

    def _take(self, idx: NDArray) -> None:
        """Keep the nodes ``idx`` (indices or a boolean mask) in every per-node array."""
        assert self._d is not None
        self._q, self._t, self._clear = self._q[idx], self._t[idx], self._clear[idx]
        self._alpha, self._prev, self._ref = self._alpha[idx], self._prev[idx], self._ref[idx]
        self._d = LinkDistances(*(f[idx] for f in self._d))

    def _interior_force(self, external: NDArray) -> NDArray:
        """``(N-2, n)``: external + contraction + posture on the interior nodes, tangent removed."""
        p = self.params
        q = self._q
        total = external[1:-1] + contraction(q, p.contraction_gain)
        if p.posture_gain:
            total -= p.posture_gain * (q[1:-1] - self._ref[1:-1])
        return suppress_tangential(total, q)

    def _sweep(self, scene: Scene, v_max: float, remove: bool) -> bool:
        """One deformation sweep of the interior nodes; True when the state is exactly evaluated.

        ``q_j += alpha_j Gamma_j`` clamped to ``max_step`` (max-norm); ``alpha_j`` halves when
        ``Gamma_j`` reverses direction or the move is rejected, and otherwise recovers.
        """
        p = self.params
        if len(self._q) < 3:
            return True
        assert self._d is not None
        q = self._q
        gamma = self._interior_force(
            external_torques(self.arm, q, self._d, p.influence_distance, p.repulsion_gain)
        )
        alpha = self._alpha[1:-1]
        reversed_ = np.einsum("jk,jk->j", gamma, self._prev[1:-1]) < 0
        alpha = np.where(
            reversed_, np.maximum(0.5 * alpha, _MIN_STEP), np.minimum(1.0, alpha * _STEP_GROWTH)
        )
        step = alpha[:, None] * gamma
        biggest = np.max(np.abs(step), axis=1)
        step *= np.minimum(1.0, p.max_step / np.maximum(biggest, 1e-300))[:, None]
        self._prev[1:-1] = gamma
        cand = q.copy()
        cand[1:-1] += step
        t_c = node_times(cand, p.max_joint_speed)
        d_c, clear_c = self._evaluate(scene, cand, t_c)
        accept = (clear_c > p.safety_margin) | (clear_c >= self._clear)
        accept[0] = accept[-1] = True  # fixed end nodes: only the goal's time changed
        exact = bool(accept.all())
        if exact:
            self._q, self._t, self._d, self._clear = cand, t_c, d_c, clear_c
            self._alpha[1:-1] = alpha
        else:
            self._alpha[1:-1] = np.where(accept[1:-1], alpha, np.maximum(0.5 * alpha, _MIN_STEP))
            self._q = np.where(accept[:, None], cand, q)
            self._clear = np.where(accept, clear_c, self._clear)
            self._d = LinkDistances(
                *(
                    np.where(accept.reshape(-1, *([1] * (new.ndim - 1))), new, old)
                    for new, old in zip(d_c, self._d, strict=True)
                )
            )
            self._t = node_times(self._q, p.max_joint_speed)
        if remove:
            drop = removable(self.arm, self._q, self._t, self._clear, v_max, p.bubble_overlap)
            if drop.any():
                self._take(~drop)
                exact = False
        return exact

    def _close_gaps(self, scene: Scene, v_max: float) -> int | None:
        """Insert midpoints (times averaged) into segments failing the bubble test, recursively.

        A segment with a node in collision is not split (it cannot pass). Returns the first
        segment still failing, or ``None``.
        """
        p = self.params
        for depth in range(p.max_insert_depth + 1):
            ok = connected(self.arm, self._q, self._t, self._clear, v_max)
            if ok.all():
                return None
            hopeless = (self._clear[:-1] <= 0) | (self._clear[1:] <= 0)
            split = np.flatnonzero(~ok & ~hopeless)
            if split.size == 0 or depth == p.max_insert_depth:
                return int(np.flatnonzero(~ok)[0])
            if len(self._q) + split.size > p.max_nodes:
                return int(split[0])
            a, b = split, split + 1
            q_m = 0.5 * (self._q[a] + self._q[b])
            t_m = 0.5 * (self._t[a] + self._t[b])
            d_m, clear_m = self._evaluate(scene, q_m, t_m)
            assert self._d is not None
            self._q = np.insert(self._q, b, q_m, axis=0)
            self._t = np.insert(self._t, b, t_m)
            self._clear = np.insert(self._clear, b, clear_m)
            self._alpha = np.insert(self._alpha, b, np.minimum(self._alpha[a], self._alpha[b]))
            self._prev = np.insert(self._prev, b, 0.0, axis=0)
            self._ref = np.insert(self._ref, b, 0.5 * (self._ref[a] + self._ref[b]), axis=0)
            self._d = LinkDistances(
                *(np.insert(f, b, f_m, axis=0) for f, f_m in zip(self._d, d_m, strict=True))
            )
        return None  # pragma: no cover - the loop returns at depth == max_insert_depth

    def _judge(self, q_now: NDArray, gap: int | None, v_max: float) -> StripStatus:
        """The status of the final state; ``ok`` exactly when the certificate test passes."""
        clear, n_nodes = self._clear, len(self._q)
        min_c = float(clear.min())

        def broken(reason: str, node: int) -> StripStatus:
            return StripStatus(False, reason, node, min_c, n_nodes)

        if clear[-1] <= 0:
            return broken(BROKEN_GOAL, n_nodes - 1)
        if clear[0] <= 0:
            return broken(BROKEN_ATTACH, 0)
        colliding = np.flatnonzero(clear <= 0)
        if colliding.size:
            return broken(BROKEN_COLLISION, int(colliding[0]))
        if gap is not None:
            return broken(BROKEN_ATTACH if gap == 0 else BROKEN_GAP, gap)
        p = self.params
        worse = min_c < p.safety_margin and min_c < self._last_min
        self._stall = self._stall + 1 if worse else 0
        self._last_min = min_c
        if p.stall_updates and self._stall >= p.stall_updates:
            return broken(BROKEN_CONVERGENCE, int(np.argmin(clear)))
        certified = bool(np.all(connected(self.arm, self._q, self._t, clear, v_max)))
        ends = bool(np.array_equal(self._q[0], q_now) and np.array_equal(self._q[-1], self._goal))
        if not (certified and ends):  # the construction above guarantees both
            return broken(BROKEN_GAP, 0)
        return StripStatus(True, None, None, min_c, n_nodes)
