"""Strategy ``mppi`` (:mod:`sim.bench.strategies.mppi`): its properties, checked independently."""

from __future__ import annotations

import numpy as np
import pytest

from bezier.paper import GOAL, PARK
from elastic.errors import InputError, UnknownOptionError
from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Circle, Scene
from elastic.planners.certify import certify_motion
from sim.bench.strategies import GOAL_TOLERANCE, make_factory
from sim.bench.strategies.mppi import Mppi, MppiParams, shifted, via_lines
from sim.episode import EpisodeConfig
from tests.moving_world import MovingWorld
from tests.oracle import clearance_dense, path_collides

ARM = PlanarArm((10.0, 7.0), link_radius=0.1)
DT = 0.01


def drive(ctrl: Mppi, scene_at, ticks: int) -> tuple[np.ndarray, list]:
    """Run ``ctrl`` from PARK; ``scene_at(k)`` is the scene of tick k. The path and commands."""
    q = np.array(PARK)
    path, cmds = [q], []
    for k in range(ticks):
        cmd = ctrl.step(q, scene_at(k), DT)
        cmds.append(cmd)
        q = cmd.q
        path.append(q)
        if ctrl.done:
            break
    return np.array(path), cmds


def test_shifted_reads_the_sequence_later_and_repeats_the_last_knot() -> None:
    u = np.array([[0.0, 1.0], [1.0, 3.0], [2.0, 5.0]])
    assert np.array_equal(shifted(u, 1.0), [[1.0, 3.0], [2.0, 5.0], [2.0, 5.0]])
    assert np.allclose(shifted(u, 0.25), [[0.25, 1.5], [1.25, 3.5], [2.0, 5.0]])
    assert np.array_equal(shifted(u, 0.0), u)


def test_via_lines_run_through_the_via_to_the_goal_at_the_speed_limit() -> None:
    q0, goal = np.array([0.0, 0.0]), np.array([0.3, -0.15])
    vias = np.array([q0, [0.0, 0.2], [0.3, -0.15]])  # the straight line, a detour, via = goal
    v = via_lines(q0, vias, goal, steps=10, h=0.1, v_max=1.0)
    pos = q0 + 0.1 * np.cumsum(v, axis=1)  # pos[:, j] at (j + 1) 0.1 s
    assert np.max(np.abs(v)) == pytest.approx(1.0)  # never beyond the limit, at it when moving
    assert np.allclose(pos[:, -1], goal)  # all end at the goal
    assert np.allclose(pos[0, 1], [0.2, -0.1]) and np.all(v[0, 3:] == 0.0)  # 0.3 s straight
    # The detour: 0.2 s to the via (0, 0.2), then 0.35 s to the goal (joint 2 leads).
    assert np.allclose(pos[1, 1], [0.0, 0.2])
    assert np.allclose(pos[1, 2], [0.0, 0.2] + np.array([0.3, -0.35]) / 0.35 * 0.1)
    assert np.allclose(pos[1, 4], goal, atol=0.06) and np.allclose(pos[1, 5:], goal)
    assert np.allclose(via_lines(goal, goal[None], goal, 4, 0.1, 1.0), 0.0)


def test_reaches_the_goal_in_an_empty_scene() -> None:
    ctrl = Mppi(ARM, GOAL, seed=0)
    path, cmds = drive(ctrl, lambda k: Scene([]), 300)
    assert ctrl.done and np.max(np.abs(path[-1] - GOAL)) < GOAL_TOLERANCE
    assert cmds[-1].events[-1].kind == "goal_reached"
    # At 1 rad/s the leading joint needs pi/4 s: within 3 s, and never faster than the limit.
    straight = np.max(np.abs(np.array(GOAL) - PARK)) / DT
    assert straight <= len(cmds) < 300


def test_avoids_a_static_disc_on_the_straight_line() -> None:
    mid = 0.5 * (np.array(PARK) + np.array(GOAL))
    _, tips = ARM.segments(mid)
    scene = Scene([Circle(tips[-1], 1.0)])  # on the tip's straight joint-space path
    assert path_collides(ARM, scene, np.stack((PARK, GOAL)))  # the straight line is blocked
    ctrl = Mppi(ARM, GOAL, seed=3)
    path, _ = drive(ctrl, lambda k: scene, 600)
    assert ctrl.done
    assert not path_collides(ARM, scene, path)  # the executed path, densely checked


def test_respects_the_speed_limit_and_certifies_its_motion_among_moving_discs() -> None:
    for seed, v_max in ((1, 1.0), (2, 0.5), (3, 1.0)):
        world = MovingWorld.random(seed, 4, speed=(1.0, 2.5), arm=ARM, keep_clear=[PARK, GOAL])
        ctrl = Mppi(ARM, GOAL, MppiParams(max_joint_speed=v_max, samples=64), seed=seed)
        q = np.array(PARK)
        certified = 0
        for _ in range(150):
            scene = world.snapshot()
            cmd = ctrl.step(q, scene, DT)
            assert np.max(np.abs(cmd.q - q)) <= v_max * DT * (1 + 1e-12)
            assert np.allclose(cmd.qdot * DT, cmd.q - q)
            if cmd.certificate == "robust":
                certified += 1
                assert certify_motion(ARM, scene, q, cmd.q, DT)
                world.step(DT)
                assert clearance_dense(ARM, world.snapshot(), cmd.q) > 0  # the real outcome
            else:
                world.step(DT)
            q = cmd.q
        assert certified > 100


def test_holds_when_nothing_certifies() -> None:
    """An arm already touching a disc: no motion certifies, so it holds (certificate none)."""
    _, tips = ARM.segments(np.array(PARK))
    scene = Scene([Circle(tips[-1], 0.5, velocity=(1.0, 0.0))])
    ctrl = Mppi(ARM, GOAL, seed=0)
    cmd = ctrl.step(np.array(PARK), scene, DT)
    assert cmd.mode == "hold" and cmd.certificate == "none"
    assert np.array_equal(cmd.q, PARK) and ctrl.holds == 1
    assert [e.kind for e in cmd.events] == ["hold"]


def test_same_seed_same_commands() -> None:
    def commands(seed: int) -> np.ndarray:
        world = MovingWorld.random(4, 3, arm=ARM, keep_clear=[PARK, GOAL])
        ctrl = Mppi(ARM, GOAL, MppiParams(samples=32), seed=seed)
        out, q = [], np.array(PARK)
        for _ in range(60):
            q = ctrl.step(q, world.snapshot(), DT).q
            world.step(DT)
            out.append(q)
        return np.array(out)

    a, b, c = commands(5), commands(5), commands(6)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)  # the noise matters: the seed is used


def test_the_registry_builds_it_with_the_episode_seed_and_speed_limit() -> None:
    cfg = EpisodeConfig(seed=7, max_joint_speed=0.7)
    ctrl = make_factory("mppi")(ARM, np.array(GOAL), cfg)
    assert isinstance(ctrl, Mppi) and ctrl.params.max_joint_speed == 0.7
    twin = Mppi(ARM, GOAL, MppiParams(max_joint_speed=0.7), seed=7)
    scene = Scene([Circle((-5.0, 12.0), 1.0, velocity=(0.5, -1.0))])
    assert np.array_equal(ctrl.step(PARK, scene, DT).q, twin.step(PARK, scene, DT).q)


def test_params_are_validated() -> None:
    for bad in ({"samples": 2}, {"horizon": 0.0}, {"temperature": -1.0}, {"noise": np.nan},
                {"control_cost": 1.5}, {"certify": 1}, {"steps": 2.5}):  # fmt: skip
        with pytest.raises(InputError):
            MppiParams(**bad)
    with pytest.raises(UnknownOptionError, match="temperature"):
        MppiParams().replace(temprature=1.0)
    assert MppiParams().replace(samples=64).samples == 64
    assert MppiParams(horizon=1.0, steps=20).knot == pytest.approx(0.05)
    with pytest.raises(InputError):
        Mppi(ARM, GOAL, seed=-1)
