"""The timed motion value type (elastic.spacetime.timed)."""

from __future__ import annotations

import numpy as np
import pytest

from elastic import InputError
from elastic.spacetime import TimedMotion

MOTION = TimedMotion(np.array([0.0, 1.0, 3.0]), np.array([[0.0, 0.0], [1.0, -1.0], [1.0, 1.0]]))


@pytest.mark.parametrize(
    ("times", "configs"),
    [
        ([0.5, 1.0], [[0.0], [1.0]]),  # not from 0
        ([0.0, 0.0], [[0.0], [1.0]]),  # not increasing
        ([0.0, 1.0], [[0.0], [np.nan]]),
        ([0.0, 1.0], [[0.0, 1.0]]),  # shapes
        ([], np.zeros((0, 2))),
    ],
)
def test_invalid_motions_raise(times, configs) -> None:
    with pytest.raises(InputError):
        TimedMotion(np.array(times, dtype=float), np.array(configs, dtype=float))


def test_sampling_interpolates_linearly_and_holds_past_the_end() -> None:
    np.testing.assert_allclose(MOTION.at(0.5), [0.5, -0.5])
    np.testing.assert_allclose(MOTION.at(2.0), [1.0, 0.0])
    np.testing.assert_allclose(MOTION.at([5.0, -1.0]), [[1.0, 1.0], [0.0, 0.0]])
    np.testing.assert_allclose(MOTION.speeds(), [1.0, 1.0])
    np.testing.assert_allclose(MOTION.velocities(), [[1.0, -1.0], [0.0, 1.0]])


def test_one_time_is_sampled_bit_for_bit_as_an_array_of_times() -> None:
    """``at(t)`` for a Python or numpy float (the tick's fast path) equals ``at([t])[0]``, before,
    at and between rows and past the end; a non-finite time raises."""
    rng = np.random.default_rng(2)
    for rows in (1, 2, 7, 30):
        gaps = rng.uniform(1e-6, 0.2, rows - 1)
        motion = TimedMotion(np.concatenate(([0.0], np.cumsum(gaps))), rng.normal(0, 3, (rows, 3)))
        times = [*rng.uniform(-0.5, motion.duration + 0.5, 20), *motion.times, -0.0, 0]
        for t in times:
            one = motion.at(t)
            assert one.shape == (3,) and np.array_equal(one, motion.at(np.array([t]))[0])
            assert np.array_equal(motion.at(np.float64(t)), one)
    with pytest.raises(InputError):
        motion.at(float("nan"))


def test_hold_covers_the_horizon_at_rest() -> None:
    hold = TimedMotion.hold([0.3, -0.2], 1.0, 0.3)
    np.testing.assert_allclose(hold.times, [0.0, 0.3, 0.6, 0.9, 1.2])
    assert np.all(hold.configs == [0.3, -0.2]) and hold.duration >= 1.0
    assert len(TimedMotion.hold([0.0], 0.0, 0.1).times) == 1


def test_after_restarts_the_clock_where_the_motion_is() -> None:
    rest = MOTION.after(0.5)
    np.testing.assert_allclose(rest.times, [0.0, 0.5, 2.5])
    np.testing.assert_allclose(rest.configs[0], [0.5, -0.5])
    for t in np.linspace(0.0, 2.5, 11):
        np.testing.assert_allclose(rest.at(t), MOTION.at(t + 0.5), atol=1e-12)
    assert len(MOTION.after(10.0).times) == 1


def test_retime_from_joins_a_new_state_at_the_speed_limit_and_holds_to_the_horizon() -> None:
    out = MOTION.retime_from(1.0, start=[1.5, -1.0], max_joint_speed=2.0, horizon=6.0, dt=1.0)
    np.testing.assert_allclose(out.configs[0], [1.5, -1.0])
    np.testing.assert_allclose(out.times[:3], [0.0, 0.25, 2.25])  # 0.5 rad at 2 rad/s first
    assert out.duration >= 6.0 and np.all(out.configs[-1] == [1.0, 1.0])
    assert np.all(out.speeds() <= 2.0 + 1e-12)
    with pytest.raises(InputError):
        MOTION.retime_from(1.0, start=[1.5, -1.0])
