"""Tests of elastic.planners.trajectory: resampling, length, timing, validation."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bezier.paper import ARM, PARK
from elastic.errors import InputError
from elastic.planners.trajectory import MAX_RESAMPLE_ROWS, Trajectory

SETTINGS = settings(max_examples=60, derandomize=True, deadline=None)


def random_path(seed: int, timed: bool) -> Trajectory:
    rng = np.random.default_rng(seed)
    n_rows, n_joints = int(rng.integers(2, 12)), int(rng.integers(1, 4))
    q = np.cumsum(rng.normal(0, 0.5, (n_rows, n_joints)), axis=0)
    if rng.random() < 0.3:
        q[2 % n_rows] = q[1]  # a zero-length segment
    if not timed:
        return Trajectory(q)
    t = np.cumsum(rng.uniform(0, 1, n_rows))
    if rng.random() < 0.3:
        t[1] = t[0]  # a zero-duration segment
    return Trajectory(q, t)


def fraction_on_segment(row: np.ndarray, a: np.ndarray, b: np.ndarray) -> float | None:
    """The fraction f with ``row == a + f (b - a)`` (within 1e-9), or None if off the segment."""
    d = b - a
    f = 0.0 if d @ d == 0 else float(np.clip((row - a) @ d / (d @ d), 0, 1))
    return f if np.linalg.norm(a + f * d - row) < 1e-9 else None


@SETTINGS
@given(seed=st.integers(0, 2**32 - 1), step=st.floats(0.01, 1.0), timed=st.booleans())
def test_resample_keeps_rows_bounds_step_and_interpolates_times(
    seed: int, step: float, timed: bool
) -> None:
    traj = random_path(seed, timed)
    res = traj.resample(step)
    assert res.max_step <= step + 1e-9
    assert res.configs.shape[1] == traj.configs.shape[1]
    np.testing.assert_array_equal(res.start, traj.start)
    np.testing.assert_array_equal(res.end, traj.end)
    # Every original row appears, in order.
    idx: list[int] = []
    for row in traj.configs:
        hits = np.flatnonzero(np.all(np.abs(res.configs - row) < 1e-12, axis=1))
        later = hits[hits > idx[-1]] if idx else hits[:1]
        assert later.size, "original row missing"
        idx.append(int(later[0]))
    assert idx[0] == 0 and idx[-1] == len(res) - 1
    # The rows between originals j and j+1 lie on segment j; times are interpolated linearly.
    for j in range(len(traj) - 1):
        a, b = traj.configs[j], traj.configs[j + 1]
        for i in range(idx[j], idx[j + 1] + 1):
            f = fraction_on_segment(res.configs[i], a, b)
            assert f is not None
            if timed and np.any(a != b):
                assert res.times is not None and traj.times is not None
                t_lin = traj.times[j] + f * (traj.times[j + 1] - traj.times[j])
                np.testing.assert_allclose(res.times[i], t_lin, atol=1e-9)
    if timed:
        assert res.times is not None and traj.times is not None
        assert np.all(np.diff(res.times) >= 0)
        np.testing.assert_allclose(res.times[idx], traj.times)
    else:
        assert res.times is None
    # Resampling moves along the same path, so the length is unchanged.
    np.testing.assert_allclose(res.length, traj.length, rtol=1e-12, atol=1e-12)


def test_resample_row_count_and_evenness() -> None:
    traj = Trajectory([[0.0, 0.0], [1.0, -0.5], [1.0, -0.5], [1.05, -0.5]], [0, 2, 3, 4])
    res = traj.resample(0.3)
    # ceil(1/0.3) = 4 parts, a zero-length segment stays one part, ceil(0.05/0.3) = 1.
    assert len(res) == 4 + 1 + 1 + 1
    np.testing.assert_allclose(np.diff(res.configs[:5], axis=0), [[0.25, -0.125]] * 4)
    assert res.times is not None
    np.testing.assert_allclose(res.times, [0, 0.5, 1.0, 1.5, 2, 3, 4])


def test_resample_exact_multiple_does_not_add_rows() -> None:
    traj = Trajectory([[0.0], [1.0]])
    assert len(traj.resample(0.25)) == 5
    assert len(traj.resample(2.0)) == 2


def test_resample_single_row_and_bad_step() -> None:
    one = Trajectory([[0.3, 0.2]])
    assert len(one.resample(0.1)) == 1
    two = Trajectory([[0.0, 0.0], [1.0, 1.0]])
    for bad in (0.0, -0.1, np.nan, np.inf):
        with pytest.raises(InputError):
            two.resample(bad)


def test_resample_refuses_too_many_rows_before_allocating() -> None:
    # The case: resample(1e-9) tried to build a billion rows.
    two = Trajectory([[0.0, 0.0], [1.0, 1.0]])
    assert 2**19 < MAX_RESAMPLE_ROWS < 2**20
    for step in (1e-9, 2.0**-20, 1e-300):
        with pytest.raises(InputError, match="rows"):
            two.resample(step)
    huge = Trajectory([[0.0], [1e300], [-1e300]])  # segment lengths overflow to inf
    with pytest.raises(InputError, match="rows"):
        huge.resample(1.0)
    assert len(two.resample(2.0**-19)) == 2**19 + 1  # exact steps: 2^19 parts


def test_length_and_max_step_known_answers() -> None:
    traj = Trajectory([[0.0, 0.0], [3.0, 4.0], [3.0, 4.0], [3.0, 3.0]])
    assert traj.length == pytest.approx(6.0)
    assert traj.max_step == pytest.approx(4.0)
    assert Trajectory([[1.0, 2.0]]).length == 0.0
    assert Trajectory([[1.0, 2.0]]).max_step == 0.0


@SETTINGS
@given(seed=st.integers(0, 2**32 - 1), speed=st.floats(0.1, 10.0), t0=st.floats(-5, 5))
def test_timed_moves_fastest_joint_at_max_speed(seed: int, speed: float, t0: float) -> None:
    traj = random_path(seed, timed=False)
    timed = traj.timed(speed, t0)
    assert timed.times is not None
    np.testing.assert_array_equal(timed.configs, traj.configs)
    assert timed.times[0] == t0
    dt = np.diff(timed.times)
    fastest = np.max(np.abs(np.diff(traj.configs, axis=0)), axis=1)
    np.testing.assert_allclose(dt * speed, fastest, rtol=1e-12, atol=1e-12)
    moving = fastest > 0
    np.testing.assert_allclose(fastest[moving] / dt[moving], speed, rtol=1e-12)


def test_timed_single_row_and_bad_speed() -> None:
    one = Trajectory([[0.1, 0.2]]).timed(1.0, 3.0)
    assert one.times is not None
    np.testing.assert_array_equal(one.times, [3.0])
    for bad in (0.0, -1.0, np.nan):
        with pytest.raises(InputError):
            Trajectory([[0.0], [1.0]]).timed(bad)


def test_accessors() -> None:
    arm = ARM
    q = np.array([PARK, [0.0, 0.0]])
    traj = Trajectory(q)
    assert len(traj) == 2 and traj.times is None
    np.testing.assert_array_equal(traj.start, q[0])
    np.testing.assert_array_equal(traj.end, q[1])
    np.testing.assert_allclose(traj.end_effector(arm), arm.end_effector(q))
    np.testing.assert_allclose(traj.end_effector(arm)[1], [17.0, 0.0])
    re = traj.with_times([1.0, 2.0])
    assert re.times is not None
    np.testing.assert_array_equal(re.times, [1.0, 2.0])
    np.testing.assert_array_equal(re.configs, q)


@pytest.mark.parametrize(
    ("configs", "times"),
    [
        ([1.0, 2.0], None),  # 1-D
        (np.zeros((0, 2)), None),  # no rows
        (np.zeros((3, 0)), None),  # no joints
        ([[0.0, np.nan], [1.0, 1.0]], None),
        ([[0.0, np.inf]], None),
        (np.zeros((2, 2, 2)), None),
        ([[0.0], [1.0]], [0.0]),  # wrong number of times
        ([[0.0], [1.0]], [[0.0, 1.0]]),
        ([[0.0], [1.0]], [1.0, 0.5]),  # decreasing
        ([[0.0], [1.0]], [0.0, np.nan]),
        ("abc", None),
    ],
)
def test_invalid_trajectories_raise_input_error(configs: object, times: object) -> None:
    with pytest.raises(InputError):
        Trajectory(configs, times)  # type: ignore[arg-type]


def test_trajectory_is_immutable_and_copies_input() -> None:
    q = np.array([[0.0, 0.0], [1.0, 1.0]])
    t = np.array([0.0, 1.0])
    traj = Trajectory(q, t)
    q[0, 0], t[1] = 5.0, 9.0
    assert traj.configs[0, 0] == 0.0 and traj.times is not None and traj.times[1] == 1.0
    with pytest.raises(ValueError):
        traj.configs[0, 0] = 1.0
    with pytest.raises(ValueError):
        traj.times[0] = 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        traj.configs = q  # type: ignore[misc]
