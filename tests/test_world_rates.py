"""The world's acceleration and jerk limits (sim.rate_limits): clamped commands, finite
differences of the configurations taken, violation counts, braking, and no change without them."""

from __future__ import annotations

import numpy as np

from bezier.paper import GOAL, PARK
from elastic.geometry.arm import PlanarArm
from sim.world import World

DT = 0.01
A, J = 2.0, 20.0


def world_of(arm: PlanarArm) -> World:
    return World(arm, mode="static", n_obstacles=0, dt=DT)


def second_differences(qs: np.ndarray) -> np.ndarray:
    return (qs[2:] - 2 * qs[1:-1] + qs[:-2]) / DT**2


def run(world: World, commands: np.ndarray) -> np.ndarray:
    """``(K + 1, n)`` the configurations taken, the start first."""
    qs = [world.q]
    for q in commands:
        world.step(q)
        qs.append(world.q)
    return np.array(qs)


def reversal(n: int = 60) -> np.ndarray:
    """Commands at 1 rad/s forward for n ticks, then at once 1 rad/s back: an instant reversal."""
    v = np.r_[np.ones(n), -np.ones(n)]
    return np.asarray(PARK) + np.cumsum(v * DT)[:, None] * np.array([1.0, -0.5])


def test_no_limits_takes_every_command_exactly() -> None:
    world = world_of(PlanarArm((10.0, 7.0)))
    commands = reversal()
    qs = run(world, commands)
    np.testing.assert_array_equal(qs[1:], commands)
    assert world.accel_violations == 0 and world.jerk_violations == 0
    # the world still measures the accelerations it was asked for: 200 rad/s^2 at the reversal
    assert np.abs(second_differences(qs)).max() > 100


def test_accel_limit_clamps_and_counts() -> None:
    world = world_of(PlanarArm((10.0, 7.0), max_joint_accel=A))
    qs = run(world, reversal())
    acc = second_differences(np.vstack((qs[:1], qs)))  # at rest before the start
    assert np.abs(acc).max() <= A * (1 + 1e-9)
    np.testing.assert_allclose(world.qddot, acc[-1], atol=1e-9)
    # the start (0 -> 1 rad/s in one tick) and every tick of the slow reversal ask for too much
    assert world.accel_violations > 50
    assert world.jerk_violations == 0


def test_jerk_limit_clamps_third_differences() -> None:
    world = world_of(PlanarArm((10.0, 7.0), max_joint_accel=A, max_joint_jerk=J))
    qs = np.vstack((np.asarray(PARK)[None], run(world, reversal())))
    acc = second_differences(np.vstack((qs[:1], qs)))
    jerk = np.diff(np.vstack((np.zeros((1, 2)), acc)), axis=0) / DT
    assert np.abs(acc).max() <= A * (1 + 1e-9)
    assert np.abs(jerk).max() <= J * (1 + 1e-6)
    assert world.jerk_violations > 0 and world.accel_violations > 0


def test_commands_within_limits_are_taken_exactly_and_not_counted() -> None:
    world = world_of(PlanarArm((10.0, 7.0), max_joint_accel=A, max_joint_jerk=J))
    t = np.arange(1, 201) * DT
    # q = q0 + c (1 - cos w t): |q''| = c w^2 <= 1.2 and |q'''| = c w^3 <= 2.4 rad/s^3 here,
    # but the start needs jerk c w^2 / dt from rest: start it on a smooth ramp instead
    c, w = 0.3, 2.0
    commands = np.asarray(PARK) + (c * (w * t - np.sin(w * t)) / w)[:, None] * np.array([1, 1])
    qs = run(world, commands)
    np.testing.assert_array_equal(qs[1:], commands)
    assert world.accel_violations == 0 and world.jerk_violations == 0


def test_braking_pose_stops_within_limits_and_is_not_a_violation() -> None:
    world = world_of(PlanarArm((10.0, 7.0), max_joint_accel=A))
    v = np.array([1.0, -1.0])
    q, speed = np.asarray(PARK, dtype=float), 0.0
    for _ in range(60):  # speed up to 1 rad/s within the limit (0.02 rad/s per tick)
        speed = min(speed + A * DT, 1.0)
        q = q + speed * v * DT
        world.step(q)
    counts = world.accel_violations
    qs = [world.q]
    for _ in range(80):
        world.step(world.braking_pose())
        qs.append(world.q)
    assert world.accel_violations == counts
    np.testing.assert_allclose(world.qdot, 0.0, atol=1e-12)
    assert np.abs(second_differences(np.array(qs))).max() <= A * (1 + 1e-9)
    # the stop takes v^2 / (2 A) = 0.25 rad, up to the discretization
    np.testing.assert_allclose(np.abs(qs[-1] - qs[0]), 0.25, atol=0.02)
    assert np.all(np.sign(qs[-1] - qs[0]) == v)


def test_unlimited_arm_braking_pose_is_its_pose() -> None:
    world = world_of(PlanarArm((10.0, 7.0)))
    world.step(np.asarray(GOAL))
    np.testing.assert_array_equal(world.braking_pose(), world.q)
