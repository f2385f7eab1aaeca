"""The lookahead in hand-made pymunk worlds (real contacts), against the myopic controller.

- A pincer: two discs close in on link 2 of the arm at PARK from both sides (their routes
  scripted, the prediction exact). The myopic controller holds there and is caught; with the
  lookahead the arm leaves before the pincer closes.
- A goal occupied until 3 s by a parked disc, which then leaves; the controller sees only the
  disc's current velocity (zero while parked). The arm waits close to it with clearance and
  arrives within 1.2x the time of the campaign's perfect-foresight oracle (sim.bench.oracle).
- A disc that turns straight at the arm resting at the goal, its route hidden (the prediction
  is wrong): no contact, every loss of the invariant counted, and once the turn is seen every
  committed continuation is clear of the disc's true future.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from bezier.paper import GOAL, PARK
from elastic import Scene
from sim.bench.oracle import record, solve
from sim.episode import EpisodeConfig, elastic_controller, make_arm
from sim.world import World
from tests.lookahead_worlds import HiddenRoutes, Probe, goal_gate, pincer, run_world, turning_disc

CONFIG = EpisodeConfig(mode="static", n_obstacles=0, duration=6.0, legs=1, latency="none")
ARM = make_arm(CONFIG)


def _factory(lookahead: bool, hide: bool = False):  # type: ignore[no-untyped-def]
    def factory(arm, goal, config):  # type: ignore[no-untyped-def]
        ctrl = elastic_controller(arm, goal, config, lookahead=lookahead)
        return HiddenRoutes(ctrl) if hide else ctrl

    return factory


def test_pincer_catches_the_myopic_controller_and_not_the_lookahead() -> None:
    obstacles = pincer(ARM)
    myopic = run_world(CONFIG, ARM, obstacles, _factory(False))
    assert myopic.contacts > 0
    ahead = run_world(CONFIG, ARM, obstacles, _factory(True))
    assert ahead.contacts == 0 and ahead.min_clearance > 0.0
    assert ahead.goals_reached == 1
    assert ahead.event_counts.get("lookahead_lost", 0) == 0


def test_a_goal_occupied_until_3_s_waits_close_and_arrives_soon_after() -> None:
    obstacles = goal_gate(ARM, release=3.0, speed=1.0)
    two = replace(CONFIG, duration=8.0, legs=2)  # the oracle solves the campaign's two legs
    world = World(ARM, obstacles=obstacles, q0=PARK, goal=GOAL, dt=two.dt)
    sol = solve(two, future=record(world, two.n_ticks))
    assert sol.witness is not None
    oracle = sol.witness.arrivals[0] * two.dt
    assert 3.0 < oracle < 4.5
    one = replace(two, legs=1)
    ahead = run_world(one, ARM, obstacles, _factory(True, hide=True))
    assert ahead.contacts == 0 and ahead.min_clearance > 0.0
    assert ahead.goals_reached == 1 and ahead.time_to_goal[0] <= 1.2 * oracle
    myopic = run_world(one, ARM, obstacles, _factory(False, hide=True))
    assert myopic.time_to_goal[0] > ahead.time_to_goal[0]  # it waited at PARK


@pytest.mark.parametrize(("turn", "speed"), [(1.6, 2.0), (2.2, 3.0)])
def test_a_disc_that_turns_is_absorbed_or_the_loss_is_counted(turn: float, speed: float) -> None:
    config = replace(CONFIG, duration=5.0, dwell=3.0)  # the arm rests at the goal for 3 s
    obstacles = turning_disc(ARM, turn, speed)
    probes: list[Probe] = []

    def factory(arm, goal, cfg):  # type: ignore[no-untyped-def]
        probes.append(Probe(elastic_controller(arm, goal, cfg), hide=True))
        return probes[-1]

    result = run_world(config, ARM, obstacles, factory)
    assert result.contacts == 0
    (probe,) = probes
    truth = Scene(obstacles)  # the disc's route: its true future, from world time 0
    seen = turn + 2 * config.dt  # the first snapshot after the turn shows the new velocity
    held = broken = 0
    for now, _, _, motion in probe.rows:
        if motion is None:
            continue
        t = np.linspace(0.0, motion.duration, int(motion.duration / 5e-3) + 2)
        q = motion.at(t)
        clear = float(np.min(truth.clearance(ARM, q, now + t)))
        if clear > 0.0:
            held += 1
        else:
            broken += 1
            assert now < seen  # after the turn is seen, the continuations are right again
    lost = result.event_counts.get("lookahead_lost", 0)
    assert probe.inner.invariant_losses == lost
    assert held > 0 and broken > 0  # the turn mattered: continuations made before it were wrong
