"""The ruckig command filter (elastic.control.command_filter): limits kept by the commands, by
finite differences of the configurations, at a sharp reversal, at joint limits and at rest."""

from __future__ import annotations

import math

import numpy as np
import pytest

from elastic.control.command_filter import (
    CommandFilter,
    stopping_distance,
    stopping_speed,
)
from elastic.errors import InputError
from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Circle, Scene

DT = 0.01
A, J, V = 2.0, 20.0, 1.0
REL = 1e-8  # rounding of the differences of a profile that keeps a limit exactly


def differences(qs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Velocity, acceleration and jerk of ``qs (K, n)`` by finite differences, at rest before."""
    padded = np.vstack((qs[:1], qs[:1], qs))
    v = np.diff(padded, axis=0) / DT
    a = np.diff(v, axis=0) / DT
    return v[1:], a, np.diff(a, axis=0) / DT


def speed_up(filt: CommandFilter, q0: np.ndarray, direction: np.ndarray, ticks: int) -> list:
    qs = [q0]
    for _ in range(ticks):
        qs.append(filt.step(qs[-1], DT, target_velocity=V * direction).position)
    return qs


@pytest.mark.parametrize("jerk", [None, J])
def test_sharp_reversal_keeps_the_limits_and_does_not_overshoot(jerk: float | None) -> None:
    """At full speed forward, the target jumps behind the arm: the arm brakes, comes back and stops
    on the target; an obstacle just behind the target is never reached."""
    arm = PlanarArm((10.0, 7.0), link_radius=0.1, max_joint_accel=A, max_joint_jerk=jerk)
    filt = CommandFilter(arm, V, q0=np.zeros(2))
    qs = speed_up(filt, np.zeros(2), np.array([1.0, 0.0]), 150)
    assert filt.state is not None and filt.state.velocity[0] == pytest.approx(V)
    target = np.array([qs[-1][0] - 0.5, 0.0])
    # a disc 0.15 rad behind the target on the end effector's swing: 17 * 0.15 = 2.55 units back,
    # 1.55 clear of the end effector at the target; an overshoot of 0.1 rad would reach it
    ee = arm.end_effector(np.array([target[0] - 0.15, 0.0]))
    scene = Scene([Circle(ee, 1.0)])
    assert float(scene.clearance(arm, target - [0.1, 0.0])) < 0.0
    start = len(qs)
    accels = []
    for _ in range(400):
        out = filt.step(qs[-1], DT, target_position=target)
        accels.append(out.acceleration)
        qs.append(out.position)
    q = np.array(qs)
    v, a, j = differences(q)
    assert np.abs(np.array(accels)).max() <= A * (1 + REL)
    assert np.abs(a).max() <= A * (1 + REL)
    if jerk is not None:
        assert np.abs(j).max() <= J * (1 + REL)
    assert np.abs(v).max() <= V * (1 + REL)
    np.testing.assert_allclose(q[-1], target, atol=1e-9)
    assert q[start:, 0].min() >= target[0] - 1e-9  # no overshoot past the target
    assert float(np.min(scene.clearance(arm, q[start:]))) > 1.0


def test_velocity_reversal_keeps_the_limits() -> None:
    arm = PlanarArm((10.0, 7.0), max_joint_accel=(A, 1.0), max_joint_jerk=J)
    filt = CommandFilter(arm, V, q0=np.zeros(2))
    qs = speed_up(filt, np.zeros(2), np.array([1.0, -1.0]), 100)
    qs += speed_up(filt, qs[-1], np.array([-1.0, 1.0]), 300)[1:]
    v, a, j = differences(np.array(qs))
    assert np.all(np.abs(a).max(axis=0) <= np.array([A, 1.0]) * (1 + REL))
    assert np.abs(j).max() <= J * (1 + REL)
    np.testing.assert_allclose(v[-1], [-V, V], atol=1e-9)  # reached the reversed velocity


def test_joint_limits_are_kept_by_velocity_targets() -> None:
    arm = PlanarArm((10.0, 7.0), joint_limits=[(-0.3, 0.4), None], max_joint_accel=A)
    filt = CommandFilter(arm, V, q0=np.zeros(2))
    qs = np.array(speed_up(filt, np.zeros(2), np.array([1.0, 1.0]), 200))
    assert qs[:, 0].max() <= 0.4
    assert qs[-1, 0] == pytest.approx(0.4, abs=0.02)  # braked in time, close to the limit
    assert qs[-1, 1] > 1.0  # the unlimited joint went on (it slowed with joint 0: synchronised)
    _, a, _ = differences(qs)
    assert np.abs(a).max() <= A * (1 + REL)


def test_already_at_the_target_is_no_error() -> None:
    arm = PlanarArm((10.0, 7.0), max_joint_accel=A, max_joint_jerk=J)
    filt = CommandFilter(arm, V, q0=[0.5, 0.5])
    filt.measure([7e-16, 0.0], [0.0, 0.0])  # the leftover velocity that makes ruckig raise
    out = filt.step([0.5, 0.5], DT, target_position=[0.5, 0.5])
    np.testing.assert_array_equal(out.position, [0.5, 0.5])
    out = filt.step([0.5, 0.5], DT, target_velocity=[0.0, 0.0])
    np.testing.assert_array_equal(out.velocity, [0.0, 0.0])


def test_stopping_distance_and_speed_agree_with_a_simulated_stop() -> None:
    arm = PlanarArm((10.0, 7.0), max_joint_accel=A, max_joint_jerk=J)
    filt = CommandFilter(arm, V, q0=np.zeros(2))
    qs = speed_up(filt, np.zeros(2), np.array([1.0, 0.0]), 150)
    at = qs[-1][0]
    qs += speed_up(filt, qs[-1], np.zeros(2), 200)[1:]
    travelled = qs[-1][0] - at
    d, t = stopping_distance(V, A, J)
    assert travelled <= d + 1e-9  # an upper bound
    assert travelled == pytest.approx(d, rel=0.05)
    assert t == pytest.approx(V / A + A / J)
    assert stopping_distance(stopping_speed(d, A, J), A, J)[0] == pytest.approx(d)
    assert stopping_speed(0.25, A, math.inf) == pytest.approx(1.0)  # v^2 / (2 A) = 0.25
    assert stopping_speed(1.0, math.inf, 1.0) == pytest.approx(1.0)  # v sqrt(v / J) = 1


def test_safe_speed() -> None:
    arm = PlanarArm((10.0, 7.0), max_joint_accel=A)
    filt = CommandFilter(arm, V)
    reach = float(arm.reach.sum())  # 24: 17 for joint 0, 7 for joint 1
    assert filt.safe_speed(100.0, 1.0, 0.1) == V
    assert filt.safe_speed(0.05, 1.0, 0.1) == 0.0
    assert filt.safe_speed(math.nan, 1.0, 0.1) == 0.0
    v = filt.safe_speed(3.0, 1.5, 0.1)
    d, t = stopping_distance(v, A, math.inf)
    assert reach * d + 1.5 * t + 0.1 == pytest.approx(3.0, abs=1e-6)


def test_bad_arguments_raise() -> None:
    arm = PlanarArm((10.0, 7.0), max_joint_accel=A)
    with pytest.raises(InputError):
        CommandFilter(arm, 0.0)
    filt = CommandFilter(arm, V, q0=np.zeros(2))
    with pytest.raises(InputError):
        filt.step([0.0, math.nan], DT, target_velocity=[1.0, 0.0])
    with pytest.raises(InputError):
        filt.step([0.0, 0.0], 0.0, target_velocity=[1.0, 0.0])


def test_a_ruckig_error_is_recovered() -> None:
    """The state of an episode (seed 5, accel 2, jerk 20) where ruckig raised RuckigError
    ("error in step 2", synchronisation) for the position target, and the episode crashed: the
    step goes on, within the limits."""
    arm = PlanarArm((10.0, 7.0), max_joint_accel=A, max_joint_jerk=J)
    q = np.array([1.7038103083651654, 0.9203419023101467])
    v = np.array([-0.7202531903612394, -0.7324217516687358])
    a = np.array([1.9616339494031485, 2.0])
    filt = CommandFilter(arm, V, q0=q)
    filt.measure(v, a)  # the filter's state is the measured one
    goal = np.array([1.5707963267948966, 0.7853981633974483])
    out = filt.propose(q, DT, target_position=goal)
    assert np.all(np.isfinite(out.position))
    dv = (out.position - q) / DT
    assert np.abs((dv - v) / DT).max() <= A * (1 + REL)
    assert np.abs((dv - v) / DT - a).max() / DT <= J * (1 + REL)


def test_no_profile_falls_back_to_the_discrete_stop(monkeypatch: pytest.MonkeyPatch) -> None:
    arm = PlanarArm((10.0, 7.0), max_joint_accel=A)
    filt = CommandFilter(arm, V, q0=np.zeros(2))
    qs = speed_up(filt, np.zeros(2), np.array([1.0, 0.0]), 100)
    monkeypatch.setattr(CommandFilter, "_update", lambda self, inp, h: False)
    for _ in range(80):
        qs.append(filt.step(qs[-1], DT, target_velocity=[-1.0, 0.0]).position)
    v, a, _ = differences(np.array(qs))
    assert np.abs(a).max() <= A * (1 + REL)
    np.testing.assert_allclose(v[-1], 0.0, atol=1e-12)  # stopped
