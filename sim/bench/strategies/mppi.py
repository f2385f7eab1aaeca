"""Strategy ``mppi``: sampling-based model-predictive control over joint velocities.

Model predictive path integral control (Williams, Wagener, Goldfain, Drews, Rehg, Boots,
Theodorou, "Information Theoretic MPC for Model-Based Reinforcement Learning", ICRA 2017,
Algorithm 2), written with numpy for the planar arm. The model is the arm's kinematics,
``q_{j+1} = q_j + h v_j``, with joint velocities ``v`` clipped to the joint speed limit
``|v|_inf <= max_joint_speed``; the obstacles are predicted at constant velocity (the kernel's
``dt`` argument, as ``Scene.predict``), frozen after the strip's
``StripParams.prediction_horizon``, as the elastic strip predicts them.

Per tick, with the nominal sequence ``U (H, n)`` (knots ``h = horizon / steps`` s apart):

1. Warm start: ``U`` shifted by the tick, ``U'(t) = U(t + dt)`` (linear in the knots, the last
   knot repeated).
2. Sample: ``V_k = clip(U + eps_k, -v_max, v_max)``, ``eps_k ~ N(0, sigma^2 I)``, ``k < samples``,
   from the controller's seeded generator. Three samples are fixed: the nominal (``eps = 0``),
   holding still (``V = 0``) and the straight joint-space line to the goal at the speed limit;
   ``via_samples`` more are polylines ``q_now -> via -> goal`` at the speed limit, the via drawn
   uniformly within ``via_radius`` of ``q_now`` per joint (:func:`via_lines`). Gaussian noise
   around a nominal explores locally: behind an obstacle that blocks the straight line the
   detour (e.g. fold the elbow, then swing the shoulder) is a coherent motion of a second or more
   that white noise per knot practically never draws. The via lines are such motions; they
   enter the same importance weights (a mixture sampling distribution, a common variant).
3. Roll out ``q_{k,j} = q_now + h sum_{i<j} V_{k,i}`` and measure the clearance of every knot at
   its own time ``t_j = j h`` in one kernel call (with ``q_now`` itself at ``t = 0``).
4. Cost of a sample (lengths in the scene's units, angles in rad, times in s):

       S_k = sum_j h [w_g |q_j - g|_2 + w_hit 1(d_j <= 0) + w_c max(0, 1 - d_j / d_s)^2]
             + w_T |q_H - g|_2 + w_s sum_j |V_j - V_{j-1}|^2
             + gamma lambda sum_j U_j . eps_j / sigma^2

   (goal progress, collision, smoothness, and the information-theoretic control cost of
   Williams et al. 2017, Algorithm 2, scaled by ``gamma = 1 - alpha`` as in Williams et al.,
   "Information-Theoretic Model Predictive Control: Theory and Applications to Autonomous
   Driving", IEEE T-RO 2018, where it is ``lambda (1 - alpha)``; ``V_{-1}`` is the last
   command's velocity, a nan clearance is a hit).
5. Update: ``w_k = exp(-(S_k - min S) / lambda) / eta``, ``U <- U + sum_k w_k eps_k``.
6. Command ``q = q_now + dt clip(U_0)``, or the goal when it is within one tick's reach. The
   motion is certified for the tick as the Replanner's is
   (:func:`elastic.control.motion.certified_step`:
   robust against any obstacle motion below the scene's fastest speed, halved up to
   ``max_halvings`` times); if it fails, the first steps of the ``alternatives`` cheapest samples
   and holding still are tried, robust first, then against the constant-velocity prediction; if
   none passes the arm holds (certificate "none"). ``certify=False`` sends the MPPI command
   unchecked (an ablation for the tuning sweep).

Every tunable is a field of :class:`MppiParams`; the defaults come from the sweep on held-out
seeds documented in ``docs/TUNING.md``. The same seed gives the same commands.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from elastic.control.events import Event
from elastic.control.motion import certified_step
from elastic.errors import InputError, UnknownOptionError
from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Scene
from elastic.params import ReplannerParams, StripParams, _integer, _real
from sim.bench.strategies.base import StrategyCommand, StrategyController

PREDICTION_HORIZON = StripParams().prediction_horizon
"""s: the obstacles are predicted at constant velocity up to this, then frozen (as the strip)."""


@dataclass(frozen=True)
class MppiParams:
    """Tunables of :class:`Mppi` (validated on construction; :meth:`replace` for a copy).

    Attributes:
        samples: rollouts per tick, K (integer >= 3: the three fixed samples and noise).
        horizon: s (> 0), the rollouts' length T.
        steps: knots of the control sequence over the horizon, H (integer >= 1; ``h = T / H``).
        temperature: lambda (> 0, cost units): lower follows the best sample more closely.
        noise: sigma (rad/s, > 0), standard deviation of the velocity noise per joint and knot.
        goal_weight: w_g (1/s, >= 0) on the integrated distance to the goal (rad).
        terminal_weight: w_T (>= 0) on the distance to the goal at the horizon's end (rad).
        hit_weight: w_hit (1/s, >= 0) per second of predicted contact (clearance <= 0).
        clearance_weight: w_c (1/s, >= 0) on the barrier ``max(0, 1 - d / d_s)^2``.
        safe_distance: d_s (length, > 0), where the barrier starts.
        smooth_weight: w_s (s^2/rad^2, >= 0) on squared velocity changes between knots.
        control_cost: gamma in [0, 1], the share of the information-theoretic control cost
            (1 is Williams et al. 2017; 0 leaves the samples' weights to the task cost).
        via_samples: polyline samples through a random via per tick (integer >= 0, at most
            ``samples - 3``); 0 is plain MPPI.
        via_radius: rad (> 0), the vias' range per joint around ``q_now``.
        alternatives: cheapest samples whose first step is tried when the command fails its
            certificate (integer >= 0).
        certify: certify every command for the tick (False: send it unchecked).
        max_joint_speed: rad/s (> 0), the speed limit of every joint.
    """

    samples: int = 256
    horizon: float = 1.0
    steps: int = 20
    temperature: float = 0.1
    noise: float = 0.5
    goal_weight: float = 1.0
    terminal_weight: float = 1.0
    hit_weight: float = 100.0
    clearance_weight: float = 10.0
    safe_distance: float = 1.0
    smooth_weight: float = 0.01
    control_cost: float = 0.0
    via_samples: int = 0
    via_radius: float = 1.5
    alternatives: int = 4
    certify: bool = True
    max_joint_speed: float = 1.0

    def __post_init__(self) -> None:
        _integer(self, "samples", 3)
        _integer(self, "steps", 1)
        _integer(self, "alternatives", 0)
        _integer(self, "via_samples", 0, self.samples - 3)
        names = ("horizon", "temperature", "noise", "safe_distance", "via_radius")
        for name in (*names, "max_joint_speed"):
            _real(self, name, 0.0, strict=True)
        for name in (
            "goal_weight",
            "terminal_weight",
            "hit_weight",
            "clearance_weight",
            "smooth_weight",
        ):
            _real(self, name, 0.0, strict=False)
        _real(self, "control_cost", 0.0, strict=False, high=1.0)
        if not isinstance(self.certify, bool):
            raise InputError(f"certify must be a bool, got {self.certify!r}")

    @property
    def knot(self) -> float:
        """h = horizon / steps (s), the time between knots."""
        return self.horizon / self.steps

    def replace(self, **overrides: Any) -> MppiParams:
        """A copy with ``overrides`` (field names) replaced, validated.

        Raises:
            UnknownOptionError: a name that is not a field (the message lists the fields).
            InputError: a value out of its range.
        """
        valid = [f.name for f in dataclasses.fields(self)]
        for key in overrides:
            if key not in valid:
                raise UnknownOptionError("MPPI parameter", key, valid)
        return dataclasses.replace(self, **overrides)


def shifted(u: NDArray, by: float) -> NDArray:
    """``(H, n)`` the sequence ``u`` (knots ``0, h, 2h, ...`` in units of h) read ``by`` knots
    later, linear between knots, the last knot repeated past the end."""
    s = np.arange(len(u)) + by
    i = np.minimum(s.astype(int), len(u) - 1)
    j = np.minimum(i + 1, len(u) - 1)
    f = (s - np.floor(s))[:, None]
    return (1.0 - f) * u[i] + f * u[j]


def via_lines(
    q0: NDArray, vias: NDArray, goal: NDArray, steps: int, h: float, v_max: float
) -> NDArray:
    """``(m, H, n)`` knot velocities of the polylines ``q0 -> vias[i] -> goal`` (``vias (m, n)``)
    traversed at the speed limit (the leading joint at ``v_max``), stopping at the goal.

    Segment ``a -> b`` takes ``|b - a|_inf / v_max`` s; knot j's velocity is the mean velocity
    over ``[j h, (j + 1) h]``, so the knots reproduce the polyline at the knot times. A via at
    ``q0`` gives the straight line to the goal.
    """
    t = h * np.arange(steps + 1)  # (H + 1,)
    first, second = vias - q0, goal - vias  # (m, n)
    t1 = np.abs(first).max(axis=1, keepdims=True) / v_max  # (m, 1)
    t2 = np.abs(second).max(axis=1, keepdims=True) / v_max
    f1 = np.clip(t / np.maximum(t1, 1e-12), 0.0, 1.0)  # (m, H + 1); a zero-length segment is done
    f2 = np.clip((t - t1) / np.maximum(t2, 1e-12), 0.0, 1.0)
    pos = f1[..., None] * first[:, None, :] + f2[..., None] * second[:, None, :]
    return np.diff(pos, axis=1) / h


class Mppi(StrategyController):
    """MPPI toward ``goal`` (module docstring); a controller for :func:`sim.episode.run_episode`.

    Args:
        arm: the robot.
        goal: ``(n,)`` goal configuration (rad), reached when ``|q - goal|_inf <
            GOAL_TOLERANCE`` (the Replanner's default tolerance).
        params: the tunables (default :class:`MppiParams`).
        seed: seed of the sampling noise (integer >= 0): the same seed, the same commands.
    """

    def __init__(
        self, arm: PlanarArm, goal: ArrayLike, params: MppiParams | None = None, seed: int = 0
    ) -> None:
        self.params = MppiParams() if params is None else params
        if not isinstance(self.params, MppiParams):
            raise InputError(f"params must be an MppiParams, got {type(params).__name__}")
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise InputError(f"seed must be an integer >= 0, got {seed!r}")
        super().__init__(arm, goal, self.params.max_joint_speed)
        self._rng = np.random.default_rng(int(seed))
        self._certify_params = ReplannerParams(max_joint_speed=self.params.max_joint_speed)
        self._u = np.zeros((self.params.steps, arm.n))  # the nominal sequence, rad/s
        self._v_last = np.zeros(arm.n)  # the last command's velocity, rad/s

    @property
    def mode(self) -> str:
        """The last command's mode: "follow", "goal", "evade" or "hold" ("none" before any)."""
        return self._mode

    def step(self, q_now: ArrayLike, scene: Scene, dt: float) -> StrategyCommand:
        """One control tick: the configuration to be at ``dt`` seconds after ``q_now``."""
        q0, dt = self._begin(q_now, scene, dt)
        events: list[Event] = []
        at_goal = self._at_goal(q0)
        self._reached(at_goal, events)
        if at_goal:
            q, mode = self._toward_goal(q0, self.max_joint_speed * dt), "goal"
            certificate, rho0 = "unchecked", math.nan
        else:
            q, mode, certificate, rho0 = self._control(q0, scene, dt)
        if mode == "hold" and (self._mode != "hold" or certificate == "none"):
            why = "no certified motion" if certificate == "none" else "holding is cheapest"
            self._hold(events, why)
        if mode == "evade" and self._mode != "evade":
            self.evasions += 1
        cmd = self._command(q, q0, dt, events, mode, certificate, rho0)
        self._v_last = cmd.qdot.copy()
        return cmd

    # ------------------------------------------------------------------ the MPPI iteration
    def _samples(self, q0: NDArray, dt: float) -> tuple[NDArray, NDArray]:
        """``(V (K, H, n), eps (K, H, n))``: the warm-started nominal plus noise, clipped, and
        the effective noise ``V - U``; samples 0-2 are the nominal, hold and the goal line, the
        next ``via_samples`` the via lines."""
        p = self.params
        self._u = shifted(self._u, dt / p.knot)
        u = self._u
        v_max = p.max_joint_speed
        eps = self._rng.normal(0.0, p.noise, (p.samples, p.steps, self.arm.n))
        v = np.clip(u + eps, -v_max, v_max)
        v[0] = np.clip(u, -v_max, v_max)
        v[1] = 0.0
        vias = q0 + self._rng.uniform(-p.via_radius, p.via_radius, (p.via_samples + 1, self.arm.n))
        vias[0] = q0  # sample 2: the straight line to the goal
        v[2 : 3 + p.via_samples] = via_lines(q0, vias, self.goal, p.steps, p.knot, v_max)
        return v, v - u

    def _costs(self, q0: NDArray, scene: Scene, v: NDArray, eps: NDArray) -> tuple[NDArray, float]:
        """``(S (K,), clearance at q0)`` of the rollouts ``v`` (module docstring, step 4)."""
        p = self.params
        h = p.knot
        q = q0 + h * np.cumsum(v, axis=1)  # (K, H, n): knots at t = h, 2h, ..., T
        t = np.minimum(h * np.arange(1, p.steps + 1), PREDICTION_HORIZON)
        batch = np.concatenate((q0[None], q.reshape(-1, self.arm.n)))
        times = np.concatenate(([0.0], np.tile(t, p.samples)))
        d = scene.kernel(self.arm).clearance(batch, times, exact_below=p.safe_distance)
        rho0, d = float(d[0]), d[1:].reshape(p.samples, p.steps)
        hit = ~(d > 0.0)  # nan is a hit
        barrier = np.maximum(0.0, 1.0 - np.where(hit, 0.0, d) / p.safe_distance) ** 2
        dist = np.sqrt(np.einsum("khn,khn->kh", q - self.goal, q - self.goal))
        cost = h * (p.goal_weight * dist + p.hit_weight * hit + p.clearance_weight * barrier)
        dv = np.diff(v, axis=1, prepend=np.broadcast_to(self._v_last, v[:, :1].shape))
        s = cost.sum(axis=1) + p.terminal_weight * dist[:, -1]
        s += p.smooth_weight * np.einsum("khn,khn->k", dv, dv)
        s += p.control_cost * p.temperature / p.noise**2 * np.einsum("hn,khn->k", self._u, eps)
        return s, rho0

    def _control(self, q0: NDArray, scene: Scene, dt: float) -> tuple[NDArray, str, str, float]:
        """``(q, mode, certificate, clearance at q0)`` of an MPPI tick (steps 1-6)."""
        p = self.params
        v, eps = self._samples(q0, dt)
        s, rho0 = self._costs(q0, scene, v, eps)
        w = np.exp(-(s - s.min()) / p.temperature)
        w /= w.sum()
        self._u = self._u + np.einsum("k,khn->hn", w, eps)
        limit = p.max_joint_speed * dt
        if np.max(np.abs(self.goal - q0)) <= limit:
            wanted = self.goal.copy()
        else:
            wanted = q0 + dt * np.clip(self._u[0], -p.max_joint_speed, p.max_joint_speed)
        if not p.certify:
            return wanted, "follow", "unchecked", rho0
        cheapest = np.argsort(s, kind="stable")[: p.alternatives]
        candidates = [wanted, *(q0 + dt * v[cheapest, 0]), q0]
        for certificate in ("robust", "predicted"):
            for i, target in enumerate(candidates):
                q = certified_step(
                    self.arm, scene, q0, target, dt, rho0, certificate, self._certify_params
                )
                if q is not None:
                    if np.array_equal(q, q0):
                        return q, "hold", certificate, rho0
                    mode = "follow" if i == 0 and certificate == "robust" else "evade"
                    return q, mode, certificate, rho0
        return q0.copy(), "hold", "none", rho0
