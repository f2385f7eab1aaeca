"""The elastic strip: a time-stamped joint-space path that deforms away from moving obstacles.

Brock & Khatib, "Elastic Strips: A Framework for Motion Generation in Human Environments", IJRR
2002, on the elastic band of Quinlan & Khatib, "Elastic Bands: Connecting Path Planning and
Control", ICRA 1993; ``docs/ARCHITECTURE.md`` places it among the layers. One
:meth:`ElasticStrip.update` per control tick:

1. attach: drop the nodes the robot has passed, make the measured ``q_now`` node 0;
2. time stamps ``t_j`` from the joint speed limit (:func:`elastic.strip.bubbles.node_times`); with
   ``params.predict`` every node is checked against the obstacles predicted at its own time
   clamped to the prediction horizon, ``tau_j = min(t_j, H)`` (``c + v tau_j``);
3. close gaps: insert midpoints where neighbours fail the bubble test
(:mod:`elastic.strip.bubbles`);
4. ``sweeps`` deformation sweeps on the interior nodes (forces in :mod:`elastic.strip.forces`; with
   ``params.task_consistent`` projected into the end effector's null space and pulled back onto
   the path, :mod:`elastic.strip.task_consistent`): the
   force is clamped to ``max_step`` and then scaled by the node's anti-oscillation factor (halved
   when the force reverses between sweeps), and no step exceeds ``neighbour_step`` times the
   distance to the nearer neighbour; on an arm with joint limits the moved node is projected onto
   the limits' box (clipped joint by joint), so no node leaves it; a move is kept only if the
   node's clearance stays above
   ``safety_margin`` or does not decrease; redundant nodes are removed (eband's overlap test). A
   sweep whose steps are all negligible (no obstacle within the influence distance and the strip
   relaxed) is skipped, and so are the remaining ones;
5. re-evaluate exactly, close gaps again, judge: ``ok`` only when node 0 is ``q_now``, the last
   node is the goal and every node and segment passes the test of
   :func:`elastic.planners.certify.certify_path` with the clamped times, so
   ``certify_path(arm, scene, configs, prediction_times).ok``: the strip is collision-free against
   the scene predicted at the nodes' times, clamped to the horizon.

Not ok is either broken (:data:`~elastic.strip.status.BROKEN_REASONS`, the caller replans) or
:data:`~elastic.strip.status.BLOCKED_AHEAD`: a node is in collision only with the *predicted*
obstacles
(it is clear of the current snapshot; for the goal, its time stamp is also beyond the horizon) and
everything before it is certified. The strip keeps deforming and the robot may follow the
certified prefix (:attr:`ElasticStrip.certified_nodes`): replanning from scratch would likely be
blocked by the same forecast. Blocked for longer than ``blocked_timeout`` it reports no
convergence. A nan clearance counts as collision.

The arm's own constraints are in the clearance
(:meth:`elastic.geometry.clearance.ClearanceKernel.clearance`): with ``self_collision`` the
self-distance
is a term of the minimum and its repulsion is added to the obstacles'
(:mod:`elastic.geometry.self_collision`); a node outside the joint limits has clearance ``-inf``,
so a
strip that leaves them cannot be ok. The projection keeps the sweeps inside, and a midpoint of
two nodes inside the box is inside it (the box is convex).

Cost: at most one witness evaluation (distances with witness points, for the forces) per sweep
that still needs forces, and distance-only clearances for the last sweep, the final
re-evaluation and inserted midpoints (:class:`elastic.geometry.clearance.ClearanceKernel`).
"""

from __future__ import annotations

import threading
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from elastic import jit
from elastic.errors import InputError
from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Scene
from elastic.params import StripParams
from elastic.planners.certify import certify_path
from elastic.planners.trajectory import Trajectory
from elastic.strip.bubbles import connected, node_times, removable
from elastic.strip.forces import (
    contraction,
    suppress_tangential,
)
from elastic.strip.status import (
    BLOCKED_AHEAD,
    BROKEN_ATTACH,
    BROKEN_COLLISION,
    BROKEN_CONVERGENCE,
    BROKEN_GAP,
    BROKEN_GOAL,
    StripStatus,
)
from elastic.strip.task_consistent import task_consistent_force
from elastic.validate import as_config, positive

_RELAXED = 1e-9  # rad: a sweep whose largest step is below this is skipped
_WARM = threading.Event()


class ElasticStrip:
    """A time-stamped path from the robot's configuration to the goal, deformed every tick.

    Args:
        arm: the robot.
        trajectory: the initial plan; ``trajectory.start`` is the current configuration and
            ``trajectory.end`` the goal. At most ``params.max_nodes`` rows.
        params: the tunables (default :class:`~elastic.params.StripParams`).
        **overrides: fields of :class:`~elastic.params.StripParams` replacing those of ``params``.

    Attributes (read-only views, for recorders): ``configs (N, n)``, ``times (N,)`` s from now at
    which the robot reaches each node, ``prediction_times (N,)`` the times the nodes are checked
    at, ``goal (n,)``, ``status``, ``clearance (N,)`` at the prediction times,
    ``forces``/``external_forces (N, n)``, ``bubbles (N,)``, ``references (N, n)`` (the posture
    targets), ``certified_nodes``.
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
        self.params = base.replace(**overrides)
        self.arm = arm
        # Without obstacles every configuration is free (no joint limits, no self-pairs).
        self._alone_free = not (arm.has_limits or arm.self_pairs.size)
        jit.warm_up()  # the compiled kernels, before a control loop needs them
        q = np.array(trajectory.configs, dtype=float)
        if q.shape[1] != arm.n:
            raise InputError(f"trajectory has {q.shape[1]} joints, the arm has {arm.n}")
        if len(q) > self.params.max_nodes:
            raise InputError(f"trajectory has {len(q)} rows, max_nodes is {self.params.max_nodes}")
        if len(q) == 1:
            q = np.vstack((q, q))
        self._goal = q[-1].copy()
        self._goal.setflags(write=False)
        self._horizon = float(self.params.prediction_horizon)
        self._q = q
        self._alpha = np.ones(len(q))  # per-node step factor (anti-oscillation)
        self._prev = np.zeros_like(q)  # per-node force of the previous sweep
        self._ref = q.copy()  # posture targets
        self._t = node_times(q, self.params.max_joint_speed)
        self._tau = np.minimum(self._t, self._horizon)
        # The repulsion at the current nodes (zeros: none in reach), or None (stale).
        self._ext: NDArray | None = None
        self._scene: Scene | None = None
        self._clear = np.full(len(q), np.nan)
        self._stall = 0
        self._last_min = np.inf
        self._blocked = 0.0  # s the strip has been blocked ahead without a break
        self._prefix = 0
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
    def prediction_times(self) -> NDArray:
        """``(N,)`` s: ``min(times, prediction_horizon)``, the times the nodes are checked at.

        Zero offsets are used instead when ``params.predict`` is False (the current snapshot).
        """
        return self._tau if self.params.predict else np.zeros_like(self._tau)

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
        """``(N,)`` each node's clearance against the obstacles predicted at its prediction time.

        Exact below ``params.influence_distance``; a node farther than that from every polygon
        may report a lower bound (the polygons' bounding discs), itself >= the influence distance:
        enough for its bubble and its forces, and it skips the polygons' exact geometry.
        """
        return self._clear

    @property
    def certified_nodes(self) -> int:
        """How many leading nodes ``q_0 .. q_{k-1}`` form a certified path (N when ok).

        Every one of them is clear and each segment between them passes the bubble test: when
        :data:`~elastic.strip.status.BLOCKED_AHEAD` the robot may follow the strip up to node ``k -
        1``.
        """
        return self._prefix

    @property
    def references(self) -> NDArray:
        """``(N, n)`` each node's posture target (interpolated on insertion)."""
        return self._ref

    def _external(self) -> NDArray | None:
        """The repulsion at the current nodes (measured on demand), None without obstacles."""
        if self._ext is None and self._scene is not None and not self._empty(self._scene):
            self._ext = self._measure(self._scene, self._q, self._tau, True)[1]
        return self._ext

    def _empty(self, scene: Scene) -> bool:
        """No obstacle, and nothing else that makes forces (self-pairs)."""
        return len(scene) == 0 and not self.arm.self_pairs.size

    @property
    def external_forces(self) -> NDArray:
        """``(N, n)`` the repulsion ``sum_p J_p^T F_p`` on each current node (0 before update)."""
        ext = self._external()
        return np.zeros_like(self._q) if ext is None else ext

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
        """``(N,)``: rho_j shrunk by the obstacles' travel to the neighbouring prediction times.

        ``rho_j - v_max max(|tau_j - tau_{j-1}|, |tau_{j+1} - tau_j|) / 2``: two neighbours whose
        bubble bound ``D_j`` is below the sum of their bubbles pass the connection test.
        """
        v_max = self._v_max_last
        gaps = np.abs(np.diff(self._tau))
        half = 0.5 * np.maximum(np.append(gaps, 0.0), np.insert(gaps, 0, 0.0))
        return self._clear - v_max * half

    def workspace_forces(self) -> tuple[NDArray, NDArray]:
        """``(points (K, 2), vectors (K, 2))``: the repulsive forces on the current nodes' links.

        One control point per (node, link, obstacle) within the influence distance: the witness
        point on the link and ``k_r (d0 - d) n``.
        """
        if self._scene is None or not len(self._scene):
            return np.zeros((0, 2)), np.zeros((0, 2))
        p = self.params
        dt = self._tau if p.predict else None
        w = self._scene.kernel(self.arm).witnesses(self._q, dt, p.influence_distance)
        mag = p.repulsion_gain * np.maximum(p.influence_distance - w.distance, 0.0)
        active = mag > 0
        points, vectors = w.point[active], mag[active] * w.normal[active]
        return np.stack((points.real, points.imag), -1), np.stack((vectors.real, vectors.imag), -1)

    def path_certified(self, scene: Scene) -> bool:
        """``certify_path`` on the nodes at their prediction times (static unless ``predict``)."""
        times = self._tau if self.params.predict else None
        return bool(certify_path(self.arm, scene, self._q, times).ok)

    # ----------------------------------------------------------------------------- the update
    def update(self, scene: Scene, q_now: ArrayLike, dt: float) -> StripStatus:
        """Attach ``q_now``, deform the strip against ``scene`` and judge it.

        Args:
            scene: the obstacles now (velocities used for prediction).
            q_now: ``(n,)`` the measured configuration.
            dt: s (>= 0) since the previous update (progress is read from ``q_now``; ``dt``
                only counts toward ``blocked_timeout``).

        Returns:
            The :class:`StripStatus`, also kept in :attr:`status`.
        """
        if not isinstance(scene, Scene):
            raise InputError(f"scene must be a Scene, got {type(scene).__name__}")
        q_now = as_config(q_now, self.arm.n, "q_now")
        dt = positive(dt, "dt", allow_zero=True)
        p = self.params
        v_max = scene.max_speed if p.predict else 0.0
        self._v_max_last = v_max
        self._scene = scene
        self._attach(q_now)
        self._retime()
        self._clear, self._ext = self._measure(scene, self._q, self._tau, True)
        self._close_gaps(scene, v_max)
        exact = True
        for sweep in range(p.sweeps):
            moved = self._sweep(scene, v_max, last=sweep == p.sweeps - 1)
            if moved is None:  # relaxed: later sweeps would not move either
                break
            exact &= moved
        if not exact:
            self._retime()
            self._clear, self._ext = self._measure(scene, self._q, self._tau, False)
        self._close_gaps(scene, v_max)
        self._status = self._judge(scene, q_now, v_max, dt)
        return self._status

    def _retime(self) -> None:
        self._t = node_times(self._q, self.params.max_joint_speed)
        self._tau = np.minimum(self._t, self._horizon)

    def _measure(
        self, scene: Scene, q: NDArray, tau: NDArray, forces: bool
    ) -> tuple[NDArray, NDArray | None]:
        """Clearances ``(N,)`` of nodes ``q (N, n)`` at times ``tau``; the repulsion if asked.

        Distance-only (the clearance kernel) without forces; with them,
        :meth:`~elastic.geometry.clearance.ClearanceKernel.repulsion`: the distances of its
        witnesses
        (polygon witnesses only for pairs within the influence distance; the others exert no
        force) and ``(N, n)`` the torques ``sum_p J_p^T F_p``, zeros when none is in reach.
        """
        if len(scene) == 0 and self._alone_free:
            return np.full(len(q), np.inf), None
        dt = tau if self.params.predict else None
        kernel = scene.kernel(self.arm)
        if not forces:
            return kernel.clearance(q, dt), None
        p = self.params
        clear, ext = kernel.repulsion(q, dt, p.influence_distance, p.repulsion_gain)
        return clear, np.zeros_like(q) if ext is None else ext

    def _attach(self, q_now: NDArray) -> None:
        """Drop the nodes the robot has passed and make ``q_now`` node 0.

        With c the node nearest to ``q_now`` (joint-space Euclidean), nodes before c are passed,
        and c too when ``|q_now - q_{c+1}| < |q_c - q_{c+1}|`` (q_now is beyond c toward c+1).
        The old node 0 (the previous measurement) is always replaced; the goal is never dropped.
        """
        q = self._q
        diff = q - q_now
        c = int(np.argmin(np.add.reduce(diff * diff, axis=1)))
        if c < len(q) - 1:
            ahead, seg = q_now - q[c + 1], q[c] - q[c + 1]
            if ahead @ ahead < seg @ seg:
                c += 1
        k = min(max(c, 1), len(q) - 1)
        q = q[k - 1 :].copy()
        q[0] = q_now
        self._q = q
        self._alpha = self._alpha[k - 1 :].copy()
        self._alpha[0] = 1.0
        self._prev = self._prev[k - 1 :].copy()
        self._prev[0] = 0.0
        self._ref = self._ref[k - 1 :].copy()
        self._ref[0] = q_now

    def _take(self, keep: NDArray) -> None:
        """Keep the nodes ``keep`` (a boolean mask) in every per-node array."""
        self._q, self._t, self._clear = self._q[keep], self._t[keep], self._clear[keep]
        self._tau = self._tau[keep]
        self._alpha, self._prev, self._ref = self._alpha[keep], self._prev[keep], self._ref[keep]
        if self._ext is not None:
            self._ext = self._ext[keep]

    def _interior_force(self, external: NDArray | None) -> NDArray:
        """``(N-2, n)``: external + contraction + posture on the interior nodes, tangent removed."""
        p = self.params
        q = self._q
        total = contraction(q, p.contraction_gain)
        if external is not None:
            total += external[1:-1]
        if p.posture_gain:
            total -= p.posture_gain * (q[1:-1] - self._ref[1:-1])
        total = suppress_tangential(total, q)
        if p.task_consistent:  # the end-effector path kept (elastic.strip.task_consistent)
            return task_consistent_force(self.arm, q[1:-1], total, self._ref[1:-1])
        return total

    def _steps(self, external: NDArray | None) -> tuple[NDArray, NDArray] | None:
        """``(step (N-2, n), alpha (N-2,))`` of the interior nodes, or None when all negligible.

        ``q_j += alpha_j clamp(Gamma_j, max_step)`` (max-norm clamp), the step also at most
        ``neighbour_step`` times the distance to the nearer neighbour; ``alpha_j`` halves when
        ``Gamma_j`` reverses direction (the caller halves it for a rejected move) and otherwise
        grows by ``step_growth`` up to 1. Scaling the clamped step (not the raw force) makes the
        halving damp even when the force is far above the clamp.
        """
        p = self.params
        q = self._q
        if jit.compiled() and not p.task_consistent:  # the option has no compiled form
            return self._steps_compiled(external)
        gamma = self._interior_force(external)
        alpha = self._alpha[1:-1]
        reversed_ = np.add.reduce(gamma * self._prev[1:-1], axis=1) < 0
        alpha = np.where(
            reversed_,
            np.maximum(0.5 * alpha, p.min_step_factor),
            np.minimum(1.0, alpha * p.step_growth),
        )
        self._prev[1:-1] = gamma
        biggest = np.maximum.reduce(np.abs(gamma), axis=1)
        gaps = np.maximum.reduce(np.abs(q[1:] - q[:-1]), axis=1)  # (N-1,) max-norm spacing
        room = p.neighbour_step * np.minimum(gaps[:-1], gaps[1:])
        scale = np.minimum(alpha * p.max_step, room) / np.maximum(biggest, 1e-300)
        np.minimum(scale, alpha, out=scale)
        if not np.maximum.reduce(biggest * scale) > _RELAXED:
            return None
        return gamma * scale[:, None], alpha

    def _steps_compiled(self, external: NDArray | None) -> tuple[NDArray, NDArray] | None:
        """:meth:`_steps` by the compiled kernel (:mod:`elastic.strip.strip_kernels`)."""
        from elastic.strip import strip_kernels as _kernels_strip

        p, q = self.params, self._q
        step, alpha = np.empty((len(q) - 2, q.shape[1])), np.empty(len(q) - 2)
        ext = q if external is None else external  # not read without external forces
        factors = (p.min_step_factor, p.step_growth, p.max_step, p.neighbour_step)
        kernel: Any = _kernels_strip.steps  # a numba dispatcher
        moves = kernel(
            q, ext, external is not None, self._ref, float(p.posture_gain),
            float(p.contraction_gain), self._alpha, self._prev, factors, _RELAXED, step, alpha,
        )  # fmt: skip
        return (step, alpha) if moves else None

    def _sweep(self, scene: Scene, v_max: float, last: bool) -> bool | None:
        """One deformation sweep of the interior nodes (steps of :meth:`_steps`).

        A move is kept where the node's clearance stays above ``safety_margin`` or does not
        decrease; elsewhere the node stays and its ``alpha`` halves. Returns None when no node
        would move (nothing evaluated), else True when the state is exactly evaluated
        (clearances at the current times).
        """
        p = self.params
        q = self._q
        if len(q) < 3:
            return None
        if self._ext is None and self._scene is not None and not self._empty(self._scene):
            self._ext = self._measure(scene, q, self._tau, True)[1]
        steps = self._steps(self._ext)
        if steps is None:
            return None
        step, alpha = steps
        cand = q.copy()
        cand[1:-1] += step
        if self.arm.has_limits:  # the step projected onto the joint limits' box
            cand[1:-1] = np.clip(cand[1:-1], self.arm.lower, self.arm.upper)
        t_c = node_times(cand, p.max_joint_speed)
        tau_c = np.minimum(t_c, self._horizon)
        clear_c, ext_c = self._measure(scene, cand, tau_c, not last)
        accept = (clear_c > p.safety_margin) | (clear_c >= self._clear)
        accept[0] = accept[-1] = True  # fixed end nodes: only the goal's time changed
        exact = bool(accept.all())
        if exact:
            self._q, self._t, self._tau, self._ext, self._clear = cand, t_c, tau_c, ext_c, clear_c
            self._alpha[1:-1] = alpha
        else:
            halved = np.maximum(0.5 * alpha, p.min_step_factor)
            self._alpha[1:-1] = np.where(accept[1:-1], alpha, halved)
            self._q = np.where(accept[:, None], cand, q)
            self._clear = np.where(accept, clear_c, self._clear)
            if ext_c is not None and self._ext is not None:
                self._ext = np.where(accept[:, None], ext_c, self._ext)
            else:
                self._ext = None
            self._retime()
        if not last:
            drop = removable(self.arm, self._q, self._tau, self._clear, v_max, p.bubble_overlap)
            bad = ~(self._clear > 0)  # nan counts as collision
            drop[1:-1] |= bad[:-2] & bad[1:-1] & bad[2:]  # inside a run in collision: no use
            if drop.any():
                self._take(~drop)
                exact = False
        return exact

    def _close_gaps(self, scene: Scene, v_max: float) -> int | None:
        """Insert midpoints (times averaged) into segments failing the bubble test, recursively.

        A segment with a node in collision is not split (it cannot pass), nor is any segment
        beyond the first node in collision: the strip there cannot be certified until that node
        clears (:meth:`_judge` looks no further), and splitting it while the obstacle passes
        would only pile up nodes. Returns the first segment still failing, or ``None``.
        """
        p = self.params
        for depth in range(p.max_insert_depth + 1):
            ok = connected(self.arm, self._q, self._tau, self._clear, v_max)
            if ok.all():
                return None
            bad = ~(self._clear > 0)  # nan counts as collision
            hopeless = bad[:-1] | bad[1:]
            if bad.any():
                hopeless[int(bad.argmax()) :] = True
            long = np.maximum.reduce(np.abs(self._q[1:] - self._q[:-1]), axis=1) > p.min_split
            split = np.flatnonzero(~ok & ~hopeless & long)
            if split.size == 0 or depth == p.max_insert_depth:
                return int(np.flatnonzero(~ok)[0])
            if len(self._q) + split.size > p.max_nodes:
                return int(split[0])
            a, b = split, split + 1
            q_m = 0.5 * (self._q[a] + self._q[b])
            t_m = 0.5 * (self._t[a] + self._t[b])
            tau_m = np.minimum(t_m, self._horizon)
            clear_m, ext_m = self._measure(scene, q_m, tau_m, self._ext is not None)
            self._q = np.insert(self._q, b, q_m, axis=0)
            self._t = np.insert(self._t, b, t_m)
            self._tau = np.insert(self._tau, b, tau_m)
            self._clear = np.insert(self._clear, b, clear_m)
            self._alpha = np.insert(self._alpha, b, np.minimum(self._alpha[a], self._alpha[b]))
            self._prev = np.insert(self._prev, b, 0.0, axis=0)
            self._ref = np.insert(self._ref, b, 0.5 * (self._ref[a] + self._ref[b]), axis=0)
            if self._ext is not None and ext_m is not None:
                self._ext = np.insert(self._ext, b, ext_m, axis=0)
            else:
                self._ext = None
        return None  # pragma: no cover - the loop returns at depth == max_insert_depth

    def _gap_predicted(self, scene: Scene, j: int) -> bool:
        """Segment ``j`` fails the bubble test only by prediction: it passes on the snapshot.

        The static test ``D_j < rho_j(0) + rho_{j+1}(0)`` with both clearances measured on the
        current obstacles.
        """
        if not self.params.predict:
            return False
        q = self._q[j : j + 2]
        rho = scene.clearance(self.arm, q)
        return bool(connected(self.arm, q, np.zeros(2), rho, 0.0)[0] and rho.min() > 0)

    def _judge(self, scene: Scene, q_now: NDArray, v_max: float, dt: float) -> StripStatus:
        """The status of the final state; ``ok`` exactly when the certificate test passes.

        Broken (in this order): the goal in collision within the horizon or now; node 0 in
        collision; an interior node in collision now (not only predicted); a gap before the first
        node in collision that fails on the current snapshot too. Otherwise the first failing node
        or gap, blocked only by prediction, is :data:`BLOCKED_AHEAD` (until
        ``blocked_timeout``), and a strip squeezed for ``stall_updates`` updates does not
        converge.
        """
        p = self.params
        q, clear, n_nodes = self._q, self._clear, len(self._q)
        min_c = float(clear.min())
        seg_ok = connected(self.arm, q, self._tau, clear, v_max)
        bad = ~(clear > 0)  # nan counts as collision
        fail = bad.copy()
        fail[1:] |= ~seg_ok
        self._prefix = int(fail.argmax()) if fail.any() else n_nodes

        def broken(reason: str, node: int) -> StripStatus:
            self._blocked = 0.0
            return StripStatus(False, reason, node, min_c, n_nodes)

        def now_colliding(idx: NDArray) -> NDArray:
            """The nodes ``idx`` in collision with the current snapshot (not only predicted)."""
            if not p.predict:
                return idx
            return idx[~(scene.clearance(self.arm, q[idx]) > 0)]

        goal = n_nodes - 1
        if bad[goal] and (self._t[goal] <= self._horizon or now_colliding(np.array([goal])).size):
            return broken(BROKEN_GOAL, goal)
        if bad[0]:
            return broken(BROKEN_ATTACH, 0)
        interior = np.flatnonzero(bad[1:-1]) + 1
        colliding = now_colliding(interior) if interior.size else interior
        if colliding.size:
            return broken(BROKEN_COLLISION, int(colliding[0]))
        k = self._prefix
        if k < n_nodes and not bad[k] and not self._gap_predicted(scene, k - 1):
            return broken(BROKEN_ATTACH if k == 1 else BROKEN_GAP, k - 1)
        if k < n_nodes:  # node k, or the segment to it, is blocked by the predicted obstacles
            self._blocked += dt
            if p.blocked_timeout and self._blocked > p.blocked_timeout:  # stays broken
                return StripStatus(False, BROKEN_CONVERGENCE, k, min_c, n_nodes)
            return StripStatus(False, BLOCKED_AHEAD, k, min_c, n_nodes)
        self._blocked = 0.0
        worse = min_c < p.safety_margin and min_c < self._last_min
        self._stall = self._stall + 1 if worse else 0
        self._last_min = min_c
        if p.stall_updates and self._stall >= p.stall_updates:
            return broken(BROKEN_CONVERGENCE, int(np.argmin(clear)))
        ends = bool(np.array_equal(q[0], q_now) and np.array_equal(q[-1], self._goal))
        if not ends:  # the construction above guarantees it
            return broken(BROKEN_GAP, 0)
        return StripStatus(True, None, None, min_c, n_nodes)


def warm_up() -> None:
    """Compile (or load from numba's disk cache) the strip's kernel now, once per process, by
    deforming a small strip beside a moving circle and polygon (:func:`elastic.jit.warm_up`
    calls it; ``ElasticStrip`` calls that)."""
    if _WARM.is_set() or not jit.compiled():
        return
    _WARM.set()
    from elastic.geometry.scene import Circle, Polygon

    arm = PlanarArm((10.0, 7.0))
    scene = Scene(
        [Circle((-6.0, 12.0), 1.0, (0.5, 0.0)), Polygon([(2, 14), (4, 14), (3, 16)], (0.0, -0.5))]
    )
    rows = np.linspace((np.pi / 2, np.pi / 4), (3 * np.pi / 4, np.pi / 2), 6)
    strip = ElasticStrip(arm, Trajectory(rows))
    for _ in range(2):
        strip.update(scene, rows[0], 0.01)


jit.register_warm_up(warm_up)
