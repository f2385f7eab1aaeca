"""The lookahead's "hold" under rate limits (elastic.control.continuations.brake_tail): brake,
then hold; the braking path is checked like the rest of a continuation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from elastic.control.command_filter import stop_path, stopping_distance
from elastic.control.continuations import brake_tail, hold_tail, prefixed
from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Circle, Scene
from elastic.spacetime.check import ContinuationChecker

A, J, DT = 2.0, 20.0, 0.01


@pytest.mark.parametrize("jerk", [None, J])
def test_brake_tail_stops_where_the_limits_say_then_holds(jerk: float | None) -> None:
    arm = PlanarArm((10.0, 7.0), max_joint_accel=A, max_joint_jerk=jerk)
    v = np.array([1.0, -0.5])
    tail = brake_tail(arm, np.zeros(2), v, 1.5, 0.1)
    np.testing.assert_array_equal(tail.start, [0.0, 0.0])
    assert tail.duration >= 1.5
    d, t = stopping_distance(1.0, A, math.inf if jerk is None else J)
    assert tail.end[0] == pytest.approx(d, rel=1e-6)  # joint 0 is the slowest to stop
    assert abs(tail.end[1]) < d and np.sign(tail.end[1]) == -1
    # it moves only while braking, monotonically, and holds after
    q = tail.at(np.linspace(0.0, tail.duration, 301))
    assert np.all(np.diff(q[:, 0]) >= -1e-12) and np.all(np.diff(q[:, 1]) <= 1e-12)
    np.testing.assert_allclose(tail.at(t + 0.01), tail.end, atol=1e-12)
    np.testing.assert_allclose(tail.at(0.02), v * 0.02, atol=A * 0.02**2)  # starts at v


def test_without_rate_limits_or_at_rest_it_is_the_hold() -> None:
    plain = PlanarArm((10.0, 7.0))
    limited = PlanarArm((10.0, 7.0), max_joint_accel=A)
    q1 = np.array([0.3, 0.2])
    for arm, v in ((plain, np.array([1.0, 0.0])), (limited, np.zeros(2))):
        tail = brake_tail(arm, q1, v, 1.5, 0.1)
        ref = hold_tail(q1, 1.5, 0.1)
        np.testing.assert_array_equal(tail.times, ref.times)
        np.testing.assert_array_equal(tail.configs, ref.configs)


def test_the_braking_path_is_certified_like_the_rest() -> None:
    """An obstacle inside the braking distance but beyond one tick: holding at once would be
    certified, braking is not; one beyond the braking distance passes both."""
    arm = PlanarArm((10.0, 7.0), link_radius=0.1, max_joint_accel=A)
    q0, v = np.zeros(2), np.array([1.0, 0.0])
    q1 = q0 + v * DT
    d = stopping_distance(1.0, A, math.inf)[0]  # 0.25 rad: 4.25 units at the end effector
    for angle, braking_ok in ((0.6 * d, False), (d + 0.25, True)):
        ee = arm.end_effector(np.array([angle, 0.0]))
        checker = ContinuationChecker(arm, Scene([Circle(ee, 0.5)]))
        hold = prefixed(q0, DT, hold_tail(q1, 1.5, 0.1))
        brake = prefixed(q0, DT, brake_tail(arm, q1, v, 1.5, 0.1))
        assert checker.check(hold).ok
        assert checker.check(brake).ok is braking_ok


def test_stop_path_falls_back_to_the_bound(monkeypatch: pytest.MonkeyPatch) -> None:
    import elastic.control.command_filter as cf

    class Failing:
        def __init__(self, n: int) -> None:
            pass

        def calculate(self, inp: object, traj: object) -> object:
            return cf.Result.Error

    arm = PlanarArm((10.0, 7.0), max_joint_accel=A, max_joint_jerk=J)
    monkeypatch.setattr(cf, "Ruckig", Failing)
    times, configs = stop_path(arm, np.zeros(2), np.array([1.0, -1.0]), 0.02)
    d, t = stopping_distance(1.0, A, J)
    np.testing.assert_allclose(configs[-1], [d, -d])
    assert times[-1] == pytest.approx(t)
