"""The elastic strip: a time-stamped joint-space path that deforms away from moving obstacles.

Brock & Khatib, "Elastic Strips: A Framework for Motion Generation in Human Environments", IJRR
2002, on the elastic band of Quinlan & Khatib, "Elastic Bands: Connecting Path Planning and
Control", ICRA 1993; ``docs/ARCHITECTURE.md`` places it among the layers. One
:meth:`ElasticStrip.update` per control tick:

1. attach: drop the nodes the robot has passed, make the measured ``q_now`` node 0
   (:meth:`elastic.strip.nodes.StripNodes.attach`);
2. time stamps ``t_j = sum_{i<j} |q_{i+1} - q_i|_inf / max_joint_speed`` (s); with
   ``params.predict`` every node is checked against the obstacles predicted at its own time
   clamped to the prediction horizon, ``tau_j = min(t_j, H)`` (``c + v tau_j``;
   :mod:`elastic.strip.evaluate`);
3. close gaps: insert midpoints where neighbours fail the bubble test
   ``D_j + v_max |tau_{j+1} - tau_j| < rho_j + rho_{j+1}`` (:func:`elastic.strip.nodes.close_gaps`);
4. ``sweeps`` deformation sweeps of the interior nodes (:mod:`elastic.strip.deform`):
   ``q_j += alpha_j clamp(Gamma_j)`` with ``Gamma_j`` the repulsion, contraction and posture
   forces of :mod:`elastic.strip.forces` (with ``params.task_consistent`` projected into the end
   effector's null space and pulled back onto the path, :mod:`elastic.strip.task_consistent`),
   clamped to ``max_step`` and to ``neighbour_step`` times the distance to the nearer neighbour,
   scaled by the node's anti-oscillation factor and projected onto the joint limits' box; a move
   is kept only if the node's clearance stays above ``safety_margin`` or does not decrease;
   after each sweep but the last the redundant nodes are removed (eband's overlap test,
   :func:`elastic.strip.nodes.prune`). A sweep whose steps are all negligible (no obstacle within
   the influence distance and the strip relaxed) is skipped, and so are the remaining ones;
5. re-evaluate exactly, close gaps again, judge (:mod:`elastic.strip.judge`): ``ok`` only when
   node 0 is ``q_now``, the last node is the goal and every node and segment passes the test of
   :func:`elastic.planners.certify.certify_path` with the clamped times, so
   ``certify_path(arm, scene, configs, prediction_times).ok``: the strip is collision-free against
   the scene predicted at the nodes' times, clamped to the horizon.

Not ok is either broken (:data:`~elastic.strip.status.BROKEN_REASONS`, the caller replans) or
:data:`~elastic.strip.status.BLOCKED_AHEAD`: a node is in collision only with the *predicted*
obstacles (it is clear of the current snapshot; for the goal, its time stamp is also beyond the
horizon) and everything before it is certified. The strip keeps deforming and the robot may
follow the certified prefix (:attr:`ElasticStrip.certified_nodes`): replanning from scratch would
likely be blocked by the same forecast. Blocked for longer than ``blocked_timeout`` it reports no
convergence. A nan clearance counts as collision.

The arm's own constraints are in the clearance
(:meth:`elastic.geometry.clearance.ClearanceKernel.clearance`): with ``self_collision`` the
self-distance is a term of the minimum and its repulsion is added to the obstacles'
(:mod:`elastic.geometry.self_collision`); a node outside the joint limits has clearance ``-inf``,
so a strip that leaves them cannot be ok. The projection keeps the sweeps inside, and a midpoint
of two nodes inside the box is inside it (the box is convex).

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
from elastic.params import StripParams, legacy_joint_speed, real
from elastic.planners.certify import certify_path
from elastic.planners.trajectory import Trajectory
from elastic.strip.deform import interior_force, sweep
from elastic.strip.evaluate import NodeEvaluator
from elastic.strip.judge import Judge
from elastic.strip.nodes import StripNodes, close_gaps, prune
from elastic.strip.status import StripStatus
from elastic.validate import as_config, positive

DEFAULT_JOINT_SPEED = 1.0
"""rad/s: the joint speed limit of a strip built without one."""

_WARM = threading.Event()


class ElasticStrip:
    """A time-stamped path from the robot's configuration to the goal, deformed every tick.

    Args:
        arm: the robot.
        trajectory: the initial plan; ``trajectory.start`` is the current configuration and
            ``trajectory.end`` the goal. At most ``params.max_nodes`` rows.
        params: the tunables (default :class:`~elastic.params.StripParams`).
        max_joint_speed: rad/s (> 0, finite), the robot's joint speed limit that time-stamps the
            nodes (keyword only; default :data:`DEFAULT_JOINT_SPEED`, or for one release the
            deprecated ``params.max_joint_speed``). A
            :class:`~elastic.control.replanner.Replanner` passes its own.
        **overrides: fields of :class:`~elastic.params.StripParams` replacing those of ``params``.

    Raises:
        UnknownOptionError: an unknown keyword (the message lists the valid ones).
        InputError: a bad value.

    Attributes (read-only views, for recorders): ``configs (N, n)``, ``times (N,)`` s from now at
    which the robot reaches each node, ``prediction_times (N,)`` the times the nodes are checked
    at, ``goal (n,)``, ``status``, ``clearance (N,)`` at the prediction times,
    ``forces``/``external_forces (N, n)``, ``bubbles (N,)``, ``references (N, n)`` (the posture
    targets), ``certified_nodes``, ``max_joint_speed`` (rad/s).
    """

    def __init__(
        self,
        arm: PlanarArm,
        trajectory: Trajectory,
        params: StripParams | None = None,
        *,
        max_joint_speed: float | None = None,
        **overrides: Any,
    ) -> None:
        if not isinstance(arm, PlanarArm):
            raise InputError(f"arm must be a PlanarArm, got {type(arm).__name__}")
        if not isinstance(trajectory, Trajectory):
            raise InputError(f"trajectory must be a Trajectory, got {type(trajectory).__name__}")
        base = StripParams() if params is None else params
        if not isinstance(base, StripParams):
            raise InputError(f"params must be a StripParams, got {type(base).__name__}")
        if max_joint_speed is None:
            max_joint_speed = legacy_joint_speed(base)
        speed = DEFAULT_JOINT_SPEED if max_joint_speed is None else max_joint_speed
        self.params = base.replace(**overrides)
        self.arm = arm
        self._ev = NodeEvaluator(arm, self.params, real(speed, "max_joint_speed", 0, strict=True))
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
        self._nodes = StripNodes.from_plan(q, self._ev)
        self._judge = Judge()
        self._scene: Scene | None = None
        self._v_max_last = 0.0
        self._status = StripStatus(False, None, None, float("nan"), len(q))

    # ----------------------------------------------------------------------------- read access
    @property
    def max_joint_speed(self) -> float:
        """rad/s: the joint speed limit that time-stamps the nodes."""
        return self._ev.max_joint_speed

    @property
    def configs(self) -> NDArray:
        """``(N, n)`` the nodes, node 0 the robot's configuration at the last update."""
        return self._nodes.q

    @property
    def times(self) -> NDArray:
        """``(N,)`` s from the last update at which the robot reaches each node."""
        return self._nodes.t

    @property
    def prediction_times(self) -> NDArray:
        """``(N,)`` s: ``min(times, prediction_horizon)``, the times the nodes are checked at.

        Zero offsets are used instead when ``params.predict`` is False (the current snapshot).
        """
        tau = self._nodes.tau
        return tau if self.params.predict else np.zeros_like(tau)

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
        return self._nodes.clear

    @property
    def certified_nodes(self) -> int:
        """How many leading nodes ``q_0 .. q_{k-1}`` form a certified path (N when ok).

        Every one of them is clear and each segment between them passes the bubble test: when
        :data:`~elastic.strip.status.BLOCKED_AHEAD` the robot may follow the strip up to node
        ``k - 1``.
        """
        return self._judge.prefix

    @property
    def references(self) -> NDArray:
        """``(N, n)`` each node's posture target (interpolated on insertion)."""
        return self._nodes.ref

    def _external(self) -> NDArray | None:
        """The repulsion at the current nodes (measured on demand), None without obstacles."""
        nodes, scene = self._nodes, self._scene
        if nodes.ext is None and scene is not None and not self._ev.empty(scene):
            nodes.ext = self._ev.measure(scene, nodes.q, nodes.tau, True)[1]
        return nodes.ext

    @property
    def external_forces(self) -> NDArray:
        """``(N, n)`` the repulsion ``sum_p J_p^T F_p`` on each current node (0 before update)."""
        ext = self._external()
        return np.zeros_like(self._nodes.q) if ext is None else ext

    @property
    def forces(self) -> NDArray:
        """``(N, n)`` total force (external + contraction + posture, tangent removed) per node.

        Zero on the fixed end nodes; it is the force the next sweep would apply.
        """
        out = np.zeros_like(self._nodes.q)
        if len(out) > 2:
            out[1:-1] = interior_force(self._ev, self._nodes, self.external_forces)
        return out

    @property
    def bubbles(self) -> NDArray:
        """``(N,)``: rho_j shrunk by the obstacles' travel to the neighbouring prediction times.

        ``rho_j - v_max max(|tau_j - tau_{j-1}|, |tau_{j+1} - tau_j|) / 2``: two neighbours whose
        bubble bound ``D_j`` is below the sum of their bubbles pass the connection test.
        """
        gaps = np.abs(np.diff(self._nodes.tau))
        half = 0.5 * np.maximum(np.append(gaps, 0.0), np.insert(gaps, 0, 0.0))
        return self._nodes.clear - self._v_max_last * half

    def workspace_forces(self) -> tuple[NDArray, NDArray]:
        """``(points (K, 2), vectors (K, 2))``: the repulsive forces on the current nodes' links.

        One control point per (node, link, obstacle) within the influence distance: the witness
        point on the link and ``k_r (d0 - d) n``.
        """
        if self._scene is None or not len(self._scene):
            return np.zeros((0, 2)), np.zeros((0, 2))
        p = self.params
        dt = self._nodes.tau if p.predict else None
        w = self._scene.kernel(self.arm).witnesses(self._nodes.q, dt, p.influence_distance)
        mag = p.repulsion_gain * np.maximum(p.influence_distance - w.distance, 0.0)
        active = mag > 0
        points, vectors = w.point[active], mag[active] * w.normal[active]
        return np.stack((points.real, points.imag), -1), np.stack((vectors.real, vectors.imag), -1)

    def path_certified(self, scene: Scene) -> bool:
        """``certify_path`` on the nodes at their prediction times (static unless ``predict``)."""
        times = self._nodes.tau if self.params.predict else None
        return bool(certify_path(self.arm, scene, self._nodes.q, times).ok)

    # ----------------------------------------------------------------------------- the update
    def update(self, scene: Scene, q_now: ArrayLike, dt: float) -> StripStatus:
        """Attach ``q_now``, deform the strip against ``scene`` and judge it (module docstring).

        Args:
            scene: the obstacles now (velocities used for prediction).
            q_now: ``(n,)`` the measured configuration (rad).
            dt: s (>= 0) since the previous update (progress is read from ``q_now``; ``dt``
                only counts toward ``blocked_timeout``).

        Returns:
            The :class:`StripStatus`, also kept in :attr:`status`.
        """
        if not isinstance(scene, Scene):
            raise InputError(f"scene must be a Scene, got {type(scene).__name__}")
        q_now = as_config(q_now, self.arm.n, "q_now")
        dt = positive(dt, "dt", allow_zero=True)
        p, ev, nodes = self.params, self._ev, self._nodes
        v_max = scene.max_speed if p.predict else 0.0
        self._v_max_last = v_max
        self._scene = scene
        nodes.attach(q_now)
        nodes.retime(ev)
        nodes.clear, nodes.ext = ev.measure(scene, nodes.q, nodes.tau, True)
        close_gaps(ev, nodes, scene, v_max)
        exact = True
        for k in range(p.sweeps):
            last = k == p.sweeps - 1
            moved = sweep(ev, nodes, scene, forces=not last)
            if moved is None:  # relaxed: later sweeps would not move either
                break
            if not last and prune(ev, nodes, v_max):
                moved = False
            exact &= moved
        if not exact:
            nodes.retime(ev)
            nodes.clear, nodes.ext = ev.measure(scene, nodes.q, nodes.tau, False)
        close_gaps(ev, nodes, scene, v_max)
        self._status = self._judge(ev, nodes, self._goal, scene, q_now, v_max, dt)
        return self._status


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
