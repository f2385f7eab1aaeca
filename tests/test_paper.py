"""The paper's data: robot, scenarios and the transcribed timing tables."""

from __future__ import annotations

import numpy as np
import pytest

from bezier.paper import ARM, GOAL, PAPER_TABLES, PARK, PLATFORM, RESOLUTIONS_DEG, SCENARIOS
from elastic.geometry.scene import Circle


def test_robot_and_configurations() -> None:
    np.testing.assert_array_equal(ARM.lengths, [10.0, 7.0])
    np.testing.assert_allclose(PARK, [np.pi / 2, np.pi / 4])
    np.testing.assert_allclose(GOAL, [3 * np.pi / 4, np.pi / 2])
    # Figure 2: the park position's elbow is straight above the base.
    np.testing.assert_allclose(ARM.fk(PARK)[1], [0.0, 10.0], atol=1e-12)


def test_configurations_are_read_only() -> None:
    for q in (PARK, GOAL):
        with pytest.raises(ValueError):
            q[0] = 0.0


def test_scenarios() -> None:
    assert set(SCENARIOS) == {"1a", "1b", "2a", "2b"}
    expected = {
        "1a": ([(-13, 13)], 1.0),
        "1b": ([(-8, 8)], 1.0),
        "2a": ([(-12, 12), (12, 12), (12, -12), (-12, -12)], 0.5),
        "2b": ([(-12, 12), (12, 12), (12, -12), (-12, -12)], 2.0),
    }
    for name, (centres, radius) in expected.items():
        obs = SCENARIOS[name].obstacles
        assert all(isinstance(o, Circle) for o in obs)
        np.testing.assert_array_equal([o.center for o in obs], centres)
        assert all(o.radius == radius for o in obs)


def test_tables_shape_and_spot_values() -> None:
    assert RESOLUTIONS_DEG == (1, 2, 3, 4, 5, 6, 8, 9, 10, 12, 15, 18, 20)
    assert set(PAPER_TABLES) == {"1a", "1b", "2a", "2b"}
    for table in PAPER_TABLES.values():
        assert tuple(table) == RESOLUTIONS_DEG
    assert PAPER_TABLES["1a"][1] == (0.5062, 84.8908)
    assert PAPER_TABLES["1b"][9] == (0.1250, 1.0530)
    assert PAPER_TABLES["2a"][20] == (0.1186, 0.2344)
    assert PAPER_TABLES["2b"][4] == (0.5312, 5.2312)
    assert "Pentium IV 1.7 GHz" in PLATFORM and "5 runs" in PLATFORM


def test_bezier_faster_everywhere_and_under_half_in_all_but_two_cases() -> None:
    # The paper: faster "for all possible resolutions up to and including 20 degrees", and "in
    # all except two of the cases tested" in less than half the global method's time.
    pairs = [(name, r, b, g) for name, t in PAPER_TABLES.items() for r, (b, g) in t.items()]
    assert len(pairs) == 4 * 13
    assert all(b < g for _, _, b, g in pairs)
    not_half = sorted((name, r) for name, r, b, g in pairs if b >= g / 2)
    assert not_half == [("2a", 20), ("2b", 20)]


def _columns(name: str) -> tuple[np.ndarray, np.ndarray]:
    """``(bezier_s, global_s)`` of one table, each ``(13,)`` in resolution order."""
    table = PAPER_TABLES[name]
    rows = np.array([table[r] for r in RESOLUTIONS_DEG])
    return rows[:, 0], rows[:, 1]


def test_global_time_is_quadratic_in_one_over_resolution() -> None:
    # The configuration space has (360 / resolution)^2 cells: the global method's time falls
    # about as resolution^-2 (log-log slope -1.93 to -1.98 on the four tables).
    log_res = np.log(RESOLUTIONS_DEG)
    for name in PAPER_TABLES:
        _, global_s = _columns(name)
        slope = np.polyfit(log_res, np.log(global_s), 1)[0]
        assert -2.1 < slope < -1.85
        assert np.all(np.diff(global_s) < 0)


def test_the_gap_shrinks_as_the_resolution_coarsens() -> None:
    # The paper: "the magnitude of time difference reduces with increasing trajectory resolution".
    for name in PAPER_TABLES:
        bezier_s, global_s = _columns(name)
        assert np.all(np.diff(global_s - bezier_s) < 0)


def test_four_obstacles_more_than_double_bezier_time_at_fine_resolutions() -> None:
    # The paper: Bezier's time "more than doubling in fine resolutions (<5 degrees) as the number
    # of obstacles was increased".
    fine = np.array(RESOLUTIONS_DEG) < 5
    for one in ("1a", "1b"):
        for four in ("2a", "2b"):
            assert np.all(_columns(four)[0][fine] > 2 * _columns(one)[0][fine])
