"""Strategy ``oracle``: the witness replayed in the real world by a player that computes nothing.

:class:`OracleFactory` is the strategy's controller factory. At an episode's first leg it solves
the episode (:func:`~sim.bench.oracle.solve.solve`: the obstacles' recorded future, the bound,
the padded witness); every leg's :class:`WitnessPlayer` then commands, at tick ``k``, the
witness's configuration of tick ``k + 1``, clipped to the joint speed limit (a no-op for a
lattice witness, which moves at most ``v dt`` per joint). The players of one episode share one
tick counter, so the replay does not depend on how :func:`sim.episode.run_episode` switches legs;
it does assume each command takes effect at the next tick. Without a witness the player holds
still.

Latency (:mod:`sim.latency`): the oracle plans nothing during the episode. Its thinking (the
solve) is done in the factory, before the first step, and is charged nothing; each step is a
table look-up. So it runs with latency "none" whatever the campaign's
(:attr:`OracleFactory.latency`, which the campaign's job applies): under "measured" a look-up
would cost the one free tick anyway, but an OS pause longer than a tick (a loaded machine) or a
fixed charge would make the world run ahead of the player's tick counter and the replay would no
longer be the witness; the factory refuses any other latency. Its verdict is therefore a
function of the seeds alone: the ceiling of a controller that computes in no time, and still one
for the strategies charged latency (a tick held while computing is a motion within the speed
limit, which the bound already allows).

The replay is the proof: when it reaches both goals without a contact, the episode is solvable.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from elastic.control.events import Event
from elastic.errors import InputError
from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Scene
from sim.bench.oracle.solve import OracleParams, Solution, solve
from sim.bench.strategies.base import StrategyCommand, StrategyController
from sim.episode import EpisodeConfig
from sim.latency import Latency


class WitnessPlayer(StrategyController):
    """Plays one leg of a witness: one configuration per tick, on a clock shared by the legs.

    Args:
        arm: the arm.
        goal: ``(n,)`` this leg's goal (rad): ``done`` while ``|q - goal|_inf < GOAL_TOLERANCE``.
        configs: ``(T, n)`` the witness's configuration at every tick of the episode (empty:
            hold still).
        clock: a one-element list, the episode's tick counter (shared by the legs' players).
        max_joint_speed: rad/s: every command is clipped to ``|q - q_now|_inf <= v dt``.
    """

    def __init__(
        self,
        arm: PlanarArm,
        goal: ArrayLike,
        configs: NDArray,
        clock: list[int],
        max_joint_speed: float,
    ) -> None:
        super().__init__(arm, goal, max_joint_speed)
        self.configs = np.asarray(configs, dtype=float).reshape(-1, arm.n)
        self.clock = clock

    def step(self, q_now: ArrayLike, scene: Scene, dt: float) -> StrategyCommand:
        """The witness's next configuration (``scene`` is checked, not looked at)."""
        q0, dt = self._begin(q_now, scene, dt)
        k = self.clock[0]
        self.clock[0] = k + 1
        events: list[Event] = []
        at_goal = self._at_goal(q0)
        self._reached(at_goal, events)
        target = self.configs[min(k + 1, len(self.configs) - 1)] if len(self.configs) else q0
        limit = self.max_joint_speed * dt
        q = q0 + np.clip(target - q0, -limit, limit)
        moving = bool(np.any(q != q0))
        if not moving and not at_goal and self.holds == 0 and not len(self.configs):
            self._hold(events, "no witness")
        mode = "goal" if at_goal else ("follow" if moving else "hold")
        return self._command(q, q0, dt, events, mode)


@dataclass
class OracleFactory:
    """The ``oracle`` strategy's controller factory ``(arm, goal, config) -> WitnessPlayer``.

    Run its episodes with ``config.latency = OracleFactory.latency`` ("none": see the module
    docstring); the players assume it.

    The episode is solved at its first leg (and again for another config); then
    :meth:`record_fields` gives what the campaign adds to the oracle's episode record. One factory
    serves one episode at a time: its players share the episode's tick counter.

    Attributes:
        params: the oracle's tunables.
        solution: the last episode's :class:`~sim.bench.oracle.solve.Solution` (None before).
    """

    latency: ClassVar[Latency] = "none"
    """The latency the oracle's episode runs under, whatever the campaign's (module docstring)."""

    params: OracleParams | None = None
    solution: Solution | None = None
    _config: EpisodeConfig | None = None
    _clock: list[int] | None = None

    def __call__(self, arm: PlanarArm, goal: NDArray, config: EpisodeConfig) -> WitnessPlayer:
        if config.latency != self.latency:
            raise InputError(
                f"the oracle replays its witness tick by tick: run it with latency "
                f"{self.latency!r}, got {config.latency!r}"
            )
        if self.solution is None or config != self._config:
            self.solution = solve(config, self.params)
            self._config, self._clock = config, [0]
        assert self._clock is not None
        witness = self.solution.witness
        configs = witness.configs if witness is not None else np.zeros((0, arm.n))
        return WitnessPlayer(arm, goal, configs, self._clock, float(config.max_joint_speed))

    def record_fields(self) -> dict[str, Any]:
        """``oracle_feasible``, ``oracle_witness`` (a witness was found), ``oracle_bound_ticks``
        (the bound's earliest arrivals, when it ran), ``oracle_cells`` (lattice cells tested:
        bound, witness) and ``wall_oracle_seconds`` (its cost; wall clock)."""
        s = self.solution
        if s is None:
            return {}
        return {
            "oracle_feasible": s.feasible,
            "oracle_witness": s.witness is not None,
            "oracle_bound_ticks": None if s.bound_ticks is None else list(s.bound_ticks),
            "oracle_cells": list(s.cells),
            "wall_oracle_seconds": s.seconds,
        }
