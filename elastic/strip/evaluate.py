"""What a strip's nodes are evaluated with: their time stamps and their clearances.

Time stamps (the robot moves along the strip at its joint speed limit ``v_q``, rad/s, in its
fastest joint; :func:`elastic.strip.bubbles.node_times`):

    t_0 = 0,   t_j = sum_{i<j} |q_{i+1} - q_i|_inf / v_q   (s),

and each node is checked against the obstacles predicted at ``tau_j = min(t_j, H)`` (constant
velocity, ``c + v tau_j``; beyond the prediction horizon ``H`` the scene is frozen at its
prediction for ``H``), or against the current snapshot without ``params.predict``. Brock & Khatib
(2002) check the strip against the sensed geometry only; the prediction is this project's.

Clearance ``rho(q)`` (length units): the smallest signed distance between the arm's link capsules
and the obstacles (and the arm itself with ``self_collision``; ``-inf`` outside the joint limits),
:meth:`elastic.geometry.clearance.ClearanceKernel.clearance`. With forces, the repulsion
``Gamma_ext = sum_p J_p^T F_p`` of :mod:`elastic.strip.forces` comes with it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Scene
from elastic.params import StripParams
from elastic.strip.bubbles import node_times


@dataclass(frozen=True, eq=False)
class NodeEvaluator:
    """The fixed setting of one strip: arm, tunables, joint speed limit and horizon.

    Attributes:
        arm: the robot.
        params: the strip's tunables.
        max_joint_speed: ``v_q`` (rad/s, > 0) of the time stamps.
    """

    arm: PlanarArm
    params: StripParams
    max_joint_speed: float

    @property
    def horizon(self) -> float:
        """``H`` (s): ``params.prediction_horizon``."""
        return float(self.params.prediction_horizon)

    @property
    def alone_free(self) -> bool:
        """Without obstacles every configuration is free (no joint limits, no self-pairs)."""
        return not (self.arm.has_limits or self.arm.self_pairs.size)

    def times(self, q: NDArray) -> tuple[NDArray, NDArray]:
        """``(t (N,), tau (N,))`` s: the time stamps of nodes ``q (N, n)`` and their prediction
        times ``min(t, H)``."""
        t = node_times(q, self.max_joint_speed)
        return t, np.minimum(t, self.horizon)

    def empty(self, scene: Scene) -> bool:
        """No obstacle, and nothing else that makes forces (self-pairs)."""
        return len(scene) == 0 and not self.arm.self_pairs.size

    def measure(
        self, scene: Scene, q: NDArray, tau: NDArray, forces: bool
    ) -> tuple[NDArray, NDArray | None]:
        """Clearances ``(N,)`` of nodes ``q (N, n)`` at times ``tau (N,)`` s; the repulsion
        ``(N, n)`` if asked (else None).

        Distance-only (the clearance kernel) without forces; with them,
        :meth:`~elastic.geometry.clearance.ClearanceKernel.repulsion`: the distances of its
        witnesses (polygon witnesses only for pairs within the influence distance; the others
        exert no force) and the torques ``sum_p J_p^T F_p``, zeros when none is in reach. No
        obstacle on an arm without limits and self-pairs: ``inf`` clearances and no repulsion.
        """
        if len(scene) == 0 and self.alone_free:
            return np.full(len(q), np.inf), None
        p = self.params
        dt = tau if p.predict else None
        kernel = scene.kernel(self.arm)
        if not forces:
            return kernel.clearance(q, dt), None
        clear, ext = kernel.repulsion(q, dt, p.influence_distance, p.repulsion_gain)
        return clear, np.zeros_like(q) if ext is None else ext
