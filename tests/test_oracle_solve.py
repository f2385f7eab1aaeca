"""The oracle's sweeps on worlds whose answer is known (sim.bench.oracle.reach, .solve, .player).

- No obstacles: the earliest arrivals are the straight lattice runs, and the replay's times are
  the campaign's ``time_to_goal`` of them (legs and dwell sequenced as ``run_episode`` does).
- A gate: a disc sits on the goal configuration and leaves at a known speed; the goal clears at
  a known time, and no arrival is earlier.
- A wall: a static obstacle across link 1's sweep between PARK and GOAL blocks the only way for
  good (the joints are real numbers: going round the other way ends at goal - 2 pi, not the goal).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from bezier.paper import GOAL, PARK
from elastic.geometry.scene import Circle, Polygon, Scene
from sim.bench.oracle import (
    OracleFactory,
    OracleParams,
    bubbles,
    dwell_ticks,
    record,
    record_future,
    solve,
)
from sim.bench.strategies.base import GOAL_TOLERANCE
from sim.episode import EpisodeConfig, make_arm, run_episode
from sim.world import World
from tests.oracle import clearance_dense

BASE = EpisodeConfig(mode="moving", n_obstacles=0, duration=3.0, legs=2)
ALWAYS = OracleParams(always_bound=True)
TURN = float(np.max(np.abs(np.asarray(GOAL) - np.asarray(PARK))))  # rad, per leg


def _world(config: EpisodeConfig, obstacles: list[Circle | Polygon]) -> World:
    return World(make_arm(config), obstacles=obstacles, dt=config.dt, q0=PARK, goal=GOAL)


def _replay(config: EpisodeConfig, obstacles: list, configs: np.ndarray) -> World:
    """Step a fresh hand-made world through the witness, tick by tick."""
    world = _world(config, obstacles)
    for q in configs[1:]:
        world.step(q)
    return world


@pytest.mark.parametrize(("rate", "dwell", "speed"), [(100.0, 0.5, 1.0), (50.0, 0.3, 1.5)])
def test_dwell_ticks_repeat_the_episodes_float_sum(rate: float, dwell: float, speed: float) -> None:
    config = replace(BASE, rate=rate, dwell=dwell, max_joint_speed=speed)
    rested, ticks = 0.0, 0
    while rested < dwell:  # run_episode: rested = rested + dt at every done tick
        rested, ticks = rested + config.dt, ticks + 1
    assert dwell_ticks(config.dt, dwell) == ticks
    # the replay switches legs after exactly that many ticks at the goal, or it would fail
    sol = solve(config, ALWAYS)
    assert sol.witness is not None
    a, f = sol.witness.arrivals
    steps = math.ceil(TURN / (speed * config.dt) - 1e-9)
    assert (a, f) == (steps, steps + ticks + steps)  # straight lattice runs and the dwell
    bound = sol.bound_ticks
    assert bound is not None and bound[0] is not None and bound[1] is not None
    assert a - 1 <= bound[0] <= a and f - 4 <= bound[1] <= f  # the bound's balls and half cells
    res = run_episode(config, controller_factory=OracleFactory())
    assert res.goals_reached == 2 and res.contacts == 0
    assert res.time_to_goal == pytest.approx([a * config.dt, (f - a - ticks) * config.dt])


def test_witness_moves_within_the_speed_limit_and_keeps_its_padding() -> None:
    config = replace(BASE, n_obstacles=6, speed=2.0, seed=4, duration=4.0)
    sol = solve(config)
    assert sol.witness is not None
    q = sol.witness.configs
    v_dt = config.max_joint_speed * config.dt
    assert np.all(np.abs(np.diff(q, axis=0)) <= v_dt * (1 + 1e-9))
    future = record_future(config)
    arm = make_arm(config)
    pad = 0.5 * (bubbles(arm, v_dt) + future.max_speed * config.dt)  # per link, before chords
    for k in range(0, len(q), 5):
        scene = Scene(
            [
                Circle(p, r) if v is None else Polygon(p + v)
                for p, r, v in zip(
                    future.positions[k], future.radii, future.local_vertices, strict=True
                )
            ]
        )
        assert clearance_dense(arm, scene, q[k], point_step=0.01) >= pad.min() - 0.01
    a, f = sol.witness.arrivals
    assert np.array_equal(q[a], GOAL) and np.array_equal(q[f], PARK)
    assert np.all(q[a : a + dwell_ticks(config.dt, config.dwell)] == GOAL)


def test_a_gate_that_opens_at_a_known_time() -> None:
    """A disc on the goal's link 2 moves off it at 0.5 units/s: the goal clears at t* = 1.8 s."""
    config = replace(BASE, duration=4.0)
    arm = make_arm(config)
    elbow, tip = arm.fk(np.asarray(GOAL))[1:]
    u = (tip - elbow) / np.linalg.norm(tip - elbow)
    away = np.array([u[1], -u[0]])
    if away @ (elbow + 3.5 * u) < 0:
        away = -away  # perpendicular to link 2, away from the base
    r, v = 0.8, 0.5
    gate = [Circle(elbow + 3.5 * u, r, v * away)]
    t_open = (r + 0.1) / v  # distance to link 2 = v t, clear once above r + link radius
    sol = solve(config, ALWAYS, record(_world(config, gate), config.n_ticks))
    assert sol.feasible and sol.witness is not None and sol.bound_ticks is not None
    a_bound, a_witness = sol.bound_ticks[0], sol.witness.arrivals[0]
    assert a_bound is not None
    dt = config.dt
    # no configuration within the goal tolerance is free before the ball's bubble allows
    ball = bubbles(arm, GOAL_TOLERANCE)[1] / v
    assert t_open - ball - dt <= a_bound * dt <= t_open + dt
    # the witness arrives once the goal's clearance exceeds its padding (within a few ticks)
    pad = 0.5 * (bubbles(arm, config.max_joint_speed * dt)[1] + v * dt)
    assert t_open + pad / v - dt <= a_witness * dt <= t_open + pad / v + 3 * dt
    world = _replay(config, gate, sol.witness.configs)
    assert world.contacts == []


def test_an_obstacle_across_the_only_way_makes_the_episode_infeasible() -> None:
    """A static square on link 1's sweep between PARK's and GOAL's shoulder angles."""
    config = BASE
    mid = 0.5 * (PARK[0] + GOAL[0])
    c = 5.0 * np.array([np.cos(mid), np.sin(mid)])
    wall = [Polygon(c + 0.6 * np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]]))]
    arm = make_arm(config)
    assert Scene(wall).clearance(arm, np.asarray(PARK)) > 0.5
    assert Scene(wall).clearance(arm, np.asarray(GOAL)) > 0.5
    sol = solve(config, ALWAYS, record(_world(config, wall), config.n_ticks))
    assert not sol.feasible and sol.witness is None
    assert sol.bound_ticks == (None, None)
    # the same square out of reach: the way is open again
    far = [Polygon(wall[0].vertices + np.array([-16.0, -16.0]))]
    open_sol = solve(config, None, record(_world(config, far), config.n_ticks))
    assert open_sol.feasible and open_sol.witness is not None
    assert _replay(config, far, open_sol.witness.configs).contacts == []


def test_two_cells_per_tick_halve_the_bounds_bubble() -> None:
    """s = 2: the same straight runs for the witness (it moves up to 2 cells of v dt / 2 per
    tick), and the gate's bound still within a tick of the ball's opening."""
    config = replace(BASE, duration=2.5)
    fine = OracleParams(cells_per_tick=2, always_bound=True)
    sol = solve(config, fine)
    assert sol.lattice.h == pytest.approx(config.max_joint_speed * config.dt / 2)
    assert sol.witness is not None
    steps = math.ceil(TURN / (config.max_joint_speed * config.dt) - 1e-9)
    j = dwell_ticks(config.dt, config.dwell)
    assert sol.witness.arrivals == (steps, 2 * steps + j)
    assert np.all(np.abs(np.diff(sol.witness.configs, axis=0)) <= config.dt * (1 + 1e-9))
    assert sol.bound_ticks is not None and sol.bound_ticks[0] in (steps - 1, steps)


def test_the_oracle_solves_two_legs_only() -> None:
    with pytest.raises(ValueError, match="two legs"):
        solve(replace(BASE, legs=1))


def _lattice_search(config: EpisodeConfig) -> int | None:
    """Leg 1's earliest arrival over lattice motions only (cells ``PARK + v dt Z^2``, one per
    tick), each tick's configuration clear by ``Scene.clearance`` (no bubble, no padding): an
    independent search, whose motions are real ones."""
    arm, future = make_arm(config), record_future(config)
    h = config.max_joint_speed * config.dt
    park, goal = np.asarray(PARK), np.asarray(GOAL)
    g = (goal - park) / h
    cells = {(0, 0)}
    for k in range(1, config.n_ticks):
        scene = Scene(
            [
                Circle(p, r) if v is None else Polygon(p + v)
                for p, r, v in zip(
                    future.positions[k], future.radii, future.local_vertices, strict=True
                )
            ]
        )
        near = any(max(abs(i - g[0]), abs(j - g[1])) <= 1 for i, j in cells)
        if near and scene.clearance(arm, goal) > 0:
            return k
        grown = sorted({(i + a, j + b) for i, j in cells for a in (-1, 0, 1) for b in (-1, 0, 1)})
        clear = scene.clearance(arm, park + h * np.array(grown, dtype=float)) > 0
        cells = {c for c, ok in zip(grown, clear, strict=True) if ok}
    return None


def test_bound_and_witness_bracket_a_lattice_search() -> None:
    """bound <= any real motion's arrival <= the witness's, on a world where obstacles delay
    leg 1 (25 Hz: cells of 0.04 rad keep the search small)."""
    config = EpisodeConfig(
        mode="moving", n_obstacles=6, speed=2.0, seed=1, duration=3.0, legs=2, rate=25.0
    )
    found = _lattice_search(config)
    sol = solve(config, ALWAYS)
    assert found is not None and sol.witness is not None and sol.bound_ticks is not None
    bound, witness = sol.bound_ticks[0], sol.witness.arrivals[0]
    assert bound is not None
    assert bound <= found <= witness
    assert bound < witness and found > math.ceil(TURN / 0.04)  # the obstacles do delay it
