"""The paper's data: robot, scenarios and the transcribed timing tables."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from bezier.paper import ARM, GOAL, PAPER_TABLES, PARK, PLATFORM, RESOLUTIONS_DEG, SCENARIOS
from elastic.scene import Circle

# The team's shared folder sits beside the repository (locally and in CI).
PAPER = (
    Path(__file__).resolve().parents[2]
    / "shared"
    / "seed"
    / "fast-trajectory-generation-using-bezier-curves.txt"
)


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


def _parse_paper_tables(text: str) -> dict[str, dict[int, tuple[float, float]]]:
    """Rows ``res bezier global`` in reading order: Table 1 has a and b side by side."""
    rows = [line.split() for line in text.splitlines() if re.match(r"^\t\d+\t[\d.]+\t", line)]
    t1 = [r for r in rows if len(r) == 6]
    t2 = [r for r in rows if len(r) == 3]
    out: dict[str, dict[int, tuple[float, float]]] = {"1a": {}, "1b": {}, "2a": {}, "2b": {}}
    for r in t1:
        out["1a"][int(r[0])] = (float(r[1]), float(r[2]))
        out["1b"][int(r[3])] = (float(r[4]), float(r[5]))
    for i, r in enumerate(t2):
        out["2a" if i < 13 else "2b"][int(r[0])] = (float(r[1]), float(r[2]))
    return out


@pytest.mark.skipif(not PAPER.exists(), reason="the paper's text is not on this machine")
def test_tables_match_the_paper_text() -> None:
    parsed = _parse_paper_tables(PAPER.read_text())
    assert {k: dict(v) for k, v in PAPER_TABLES.items()} == parsed
