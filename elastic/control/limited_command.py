"""The replanner's command under acceleration and jerk limits: filtered, then certified again.

When its arm has rate limits (``PlanarArm(max_joint_accel=..., max_joint_jerk=...)``), the
:class:`~elastic.control.replanner.Replanner` passes the motion it chose, ``q_now -> q``, through
its :class:`~elastic.control.command_filter.CommandFilter`, so that a user's own loop gets commands
an arm can follow:

- "goal", and "follow" once the goal is within the arm's stopping distance
  (:meth:`~elastic.control.command_filter.CommandFilter.near`): a position target, the goal
  (the profile stops on it, coming back if it cannot stop before it);
- otherwise a velocity target ``(q - q_now) / dt``. In "follow" and "continue" its max norm is
  capped by :meth:`~elastic.control.command_filter.CommandFilter.safe_speed` of the clearance at
  ``q_now`` (the arm can stop before an obstacle at the scene's top speed reaches it), and in
  "follow" by :func:`~elastic.control.command_filter.stopping_speed` of the distance
  ``|goal - q_now|_inf`` (a lower bound on the strip's remaining length), so the arm can stop at
  the goal. Evasion is not capped.

The filtered motion ``q_now -> q_f`` differs from the certified one, so it is certified again as
every command is ("robust", else "predicted": :func:`elastic.control.motion.certificate_of`). If
it fails, the arm brakes as hard as its limits allow (velocity target 0; mode "hold") with that
motion's certificate, "none" when even braking is not certified: an arm that cannot stop in time
is in an inevitable collision state, which the lookahead's braking continuations are meant to
avoid.

While a command is being computed the arm cannot hold still; it goes on with the previous
command's intent (a servo tracks its last target), and the new command, when it arrives, is taken
from where the arm has got to: :meth:`LimitedCommands.retarget` passes an intent (the chosen step
as a velocity, or the goal) through the filter again from the measured state, certified against
the intent's scene predicted to now (:meth:`~elastic.geometry.scene.Scene.predict`: no new
perception, and only the prediction's certificate for the time elapsed).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from elastic.control.command_filter import CommandFilter
from elastic.control.motion import certificate_of
from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Scene
from elastic.params import ReplannerParams

__all__ = ["LimitedCommands", "limited_command"]


def limited_command(
    filt: CommandFilter,
    scene: Scene,
    goal: NDArray,
    q0: NDArray,
    dt: float,
    rho0: float,
    params: ReplannerParams,
    chosen: tuple[NDArray, str, str],
) -> tuple[NDArray, str, str]:
    """``(q, mode, certificate)`` the arm can take for the ``chosen`` motion from ``q0`` (module
    docstring); the filter's state becomes the command's."""
    q, mode, _ = chosen
    arm = filt.arm
    if mode == "goal" or (mode == "follow" and filt.near(goal - q0, dt)):
        out = filt.propose(q0, dt, target_position=goal)
    else:
        v = (q - q0) / dt
        if mode in ("follow", "continue"):
            cap = filt.safe_speed(rho0, scene.max_speed, params.margin)
            if mode == "follow":
                cap = min(cap, filt.stopping_speed(float(np.max(np.abs(goal - q0)))))
            top = float(np.max(np.abs(v)))
            if top > cap:
                v = v * (cap / top)
        out = filt.propose(q0, dt, target_velocity=v)
    certificate = certificate_of(arm, scene, q0, out.position, dt, rho0, params)
    if certificate == "none":
        out = filt.propose(q0, dt, target_velocity=np.zeros(arm.n))
        mode = "hold"
        certificate = certificate_of(arm, scene, q0, out.position, dt, rho0, params)
    filt.accept(out)
    return out.position, mode, certificate


@dataclass
class _Intent:
    """The last tick's chosen motion, as a step from its ``q0``, with what it was chosen in."""

    step: NDArray
    mode: str
    certificate: str
    scene: Scene
    age: float = 0.0  # s since the scene's snapshot (retargets so far)


class LimitedCommands:
    """A replanner's commands under its arm's rate limits: the filter, and the last intent.

    Args:
        arm: a rate-limited arm. goal: ``(n,)``. params: the replanner's tunables.
    """

    def __init__(self, arm: PlanarArm, goal: NDArray, params: ReplannerParams) -> None:
        self.filter = CommandFilter(arm, params.max_joint_speed)
        self.goal, self.params = goal, params
        self._intent: _Intent | None = None
        self._previous: _Intent | None = None

    def apply(
        self, scene: Scene, q0: NDArray, dt: float, rho0: float, chosen: tuple[NDArray, str, str]
    ) -> tuple[NDArray, str, str]:
        """:func:`limited_command` of the ``chosen`` motion, kept as the intent."""
        q, mode, certificate = chosen
        if self._intent is not None:
            self._intent.age += dt  # it was executed over a tick since its snapshot
        self._previous, self._intent = self._intent, _Intent(q - q0, mode, certificate, scene)
        return limited_command(self.filter, scene, self.goal, q0, dt, rho0, self.params, chosen)

    def measure(self, velocity: ArrayLike, acceleration: ArrayLike) -> None:
        """:meth:`CommandFilter.measure <elastic.control.command_filter.CommandFilter.measure>`."""
        self.filter.measure(velocity, acceleration)

    def retarget(self, q_now: NDArray, dt: float, latest: bool) -> NDArray:
        """``(n,)`` an intent taken again from ``q_now`` (module docstring): the last command's
        (``latest``) or the one before it (while the last is being computed); the hardest stop
        when there is none."""
        arm = self.filter.arm
        it = self._intent if latest else self._previous
        if it is None:
            out = self.filter.propose(q_now, dt, target_velocity=np.zeros(arm.n))
            self.filter.accept(out)
            return out.position
        scene = it.scene.predict(it.age) if it.age > 0 and len(it.scene) else it.scene
        it.age += dt
        rho0 = float(scene.clearance(arm, q_now)) if len(scene) else float("inf")
        chosen = (q_now + it.step, it.mode, it.certificate)
        return limited_command(self.filter, scene, self.goal, q_now, dt, rho0, self.params, chosen)[
            0
        ]
