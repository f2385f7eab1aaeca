"""The obstacles' recorded future (sim.bench.oracle.future) against the real world, tick by tick.

The real world is the episode's world with the arm in it, driven by a controller as
``run_episode`` drives it; until the arm first touches an obstacle its obstacles must be where
the recording (the same world, arm removed) has them, bit for bit.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from bezier.paper import GOAL
from sim.bench.oracle import OracleFactory, record_future, solve
from sim.episode import EpisodeConfig, elastic_controller, make_arm, make_world, run_episode

BASE = EpisodeConfig(duration=4.0, legs=2)


def _drive(
    config: EpisodeConfig, ticks: int, lookahead: bool = True
) -> tuple[list[np.ndarray], float, float]:
    """Leg 1 of ``config`` with the elastic controller (``lookahead=False``: the myopic one) in
    the real world: the obstacles' positions at every tick, the time of the first contact (inf:
    none) and the arm's smallest clearance."""
    arm = make_arm(config)
    world = make_world(config, arm)
    ctrl = elastic_controller(arm, np.asarray(GOAL, dtype=float), config, lookahead=lookahead)
    positions = [world.obstacle_arrays()[0].copy()]
    closest = np.inf
    for _ in range(ticks):
        scene = world.snapshot()
        closest = min(closest, float(scene.clearance(arm, world.q)))
        cmd = ctrl.step(world.q, scene, config.dt)
        world.step(cmd.q, cmd.qdot)
        positions.append(world.obstacle_arrays()[0].copy())
    first = world.contacts[0].time if world.contacts else np.inf
    return positions, first, closest


def test_recorded_motion_is_the_real_worlds_while_the_arm_touches_nothing() -> None:
    """The myopic controller's leg 1 in mixed, 8 obstacles at 3 units/s, seed 2 passes close to
    an obstacle (the lookahead keeps 0.17 away there). (With the links' shapes as sensors at
    PARK instead of removed, the recording leaves the real world's last bits within the first
    100 ticks.)"""
    config = replace(BASE, mode="mixed", n_obstacles=8, speed=3.0, seed=2)
    future = record_future(config)
    real, first, closest = _drive(config, 400, lookahead=False)
    assert first == np.inf and closest < 0.05  # passes within 0.05 of an obstacle, no touch
    for k, p in enumerate(real):
        assert np.array_equal(p, future.positions[k]), f"tick {k}"


def test_after_a_touch_the_real_world_leaves_the_recording() -> None:
    """The comparison can fail: an arm that touches an obstacle changes its motion."""
    config = replace(BASE, mode="crossing", n_obstacles=8, speed=3.0, seed=1)
    future = record_future(config)
    real, first, _ = _drive(config, 200)
    assert first < 1.9
    k_touch = int(np.ceil(first / config.dt))
    assert all(np.array_equal(real[k], future.positions[k]) for k in range(k_touch))
    assert any(not np.array_equal(real[k], future.positions[k]) for k in range(len(real)))


def test_the_witness_replay_sees_the_recorded_obstacles() -> None:
    """run_episode with the oracle's player: no contact, and every snapshot the player is given
    has the recorded obstacles (the discs' centres, bit for bit)."""
    config = replace(BASE, mode="moving", n_obstacles=6, speed=2.0, seed=3, polygons=0.0)
    sol = solve(config)
    assert sol.witness is not None
    future = record_future(config)
    seen: list[np.ndarray] = []
    oracle = OracleFactory()

    def factory(arm, goal, cfg):  # type: ignore[no-untyped-def]
        player = oracle(arm, goal, cfg)
        step = player.step

        def spy(q, scene, dt):  # type: ignore[no-untyped-def]
            seen.append(np.array([o.center for o in scene.obstacles]))
            return step(q, scene, dt)

        player.step = spy  # type: ignore[method-assign]
        return player

    res = run_episode(config, controller_factory=factory)
    assert res.contacts == 0 and res.goals_reached == 2
    for k, centres in enumerate(seen):
        assert np.array_equal(centres, future.positions[k]), f"tick {k}"
