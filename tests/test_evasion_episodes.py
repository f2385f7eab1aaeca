"""The replanner's evasion in campaign worlds where it once went wrong (issue 10's contact
mechanisms), replayed deterministically (latency "none").

The worlds were found with the oracle (``python -m sim.bench --strategies elastic,oracle
--seed 100 --latency none``, then ``python -m sim.bench.oracle --missed``): episodes the oracle's
witness solves and ``elastic`` does not. The seeds are not the README campaign's (0-2).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from numpy.typing import NDArray

from elastic.geometry.scene import Scene
from elastic.params import ReplannerParams
from sim.episode import EpisodeConfig, elastic_controller, make_arm, run_episode


class _Trace:
    """Records, per tick, ``(mode, q_now, q_cmd, scene, clearance)`` of a replanner (a probe
    around the real controller, not a double)."""

    def __init__(self) -> None:
        self.rows: list[tuple[str, NDArray, NDArray, Scene, float]] = []
        self.controllers: list[Any] = []

    def factory(self, arm: Any, goal: NDArray, config: EpisodeConfig) -> Any:
        ctrl = elastic_controller(arm, goal, config)
        self.controllers.append(ctrl)
        rows = self.rows

        class Probe:
            def __getattr__(self, name: str) -> Any:
                return getattr(ctrl, name)

            def step(self, q: NDArray, scene: Scene, dt: float) -> Any:
                cmd = ctrl.step(q, scene, dt)
                rows.append((cmd.mode, q.copy(), cmd.q.copy(), scene, float(cmd.clearance)))
                return cmd

        return Probe()


def _kept_clearance(arm: Any, scene: Scene, q0: NDArray, q: NDArray, dt: float) -> float:
    """Min clearance when the step ``q0 -> q`` is kept for ``evade_horizon`` against the
    constant-velocity prediction, at the horizon's sample times (``Scene.predict``, one
    configuration at a time)."""
    p = ReplannerParams()
    k = min(max(1, math.ceil(p.evade_horizon / dt - 1e-9)), p.max_score_samples)
    v = (q - q0) / dt
    times = np.linspace(dt, max(dt, p.evade_horizon), k)
    return min(float(scene.predict(t).clearance(arm, q0 + v * t)) for t in times)


CROSSING_5 = EpisodeConfig(
    mode="crossing", n_obstacles=5, speed=1.5, seed=101, duration=4.7, legs=2, latency="none"
)
"""Solved by the oracle's witness (time to goal 8.28 s + 0.84 s); elastic times out in it."""


@pytest.fixture(scope="module")
def crossing_5() -> _Trace:
    trace = _Trace()
    run_episode(CROSSING_5, controller_factory=trace.factory)
    return trace


def test_the_arm_leaves_evasion_only_for_a_strip_step_that_keeps_its_clearance(
    crossing_5: _Trace,
) -> None:
    """crossing, 5 discs at 1.5 units/s, seed 101: between 4.5 and 4.7 s the old replanner left
    evasion for the strip's step every other tick, a step that, kept for the horizon, was
    predicted to come within 0.17 of a disc (or through it: -0.12), while holding still was
    safe; the next tick it evaded again, and the clearance fell 0.46 -> 0.35 in 15 ticks. Now a
    tick that follows the strip right after evading takes a step predicted to stay above
    ``evade_distance`` or above the clearance it starts from."""
    config = CROSSING_5
    arm, p = make_arm(config), ReplannerParams()
    rows = crossing_5.rows
    exits = [k for k in range(1, len(rows)) if rows[k - 1][0] == "evade" and rows[k][0] == "follow"]
    for k in exits:
        _, q0, q, scene, rho0 = rows[k]
        kept = _kept_clearance(arm, scene, q0, q, config.dt)
        assert kept >= min(p.evade_distance, rho0) - 1e-9, (k, kept, rho0)
    modes = [r[0] for r in rows]
    triples = list(zip(modes, modes[1:], modes[2:], strict=False))
    assert triples.count(("evade", "follow", "evade")) == 0  # the old code: 6 from 4.54 s on
