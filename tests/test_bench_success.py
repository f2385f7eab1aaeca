"""The success-rate benchmark (``python -m sim.bench.success``): its queries and its report."""

from __future__ import annotations

import json

import numpy as np
import pytest

from bezier.paper import ARM, GOAL, PARK
from sim.bench.success import REFERENCE, main, random_query


def test_random_queries_are_free_at_both_ends_and_on_one_elbow_branch() -> None:
    rng = np.random.default_rng(11)
    for i in range(30):
        start, goal, scene = random_query(rng, ARM, paper_pair=i % 2 == 0)
        assert 1 <= len(scene.obstacles) <= 6
        assert np.all(scene.clearance(ARM, np.stack((start, goal))) > 0)
        if i % 2 == 0:
            np.testing.assert_array_equal(start, PARK)
            np.testing.assert_array_equal(goal, GOAL)
        else:
            assert np.sign(start[1]) == np.sign(goal[1])


def test_tiny_run_writes_consistent_counts(tmp_path, capsys) -> None:
    assert main(["--scenes", "6", "--seed", "2", "--out-dir", str(tmp_path)]) == 0
    res = json.loads((tmp_path / "bench-success.json").read_text())
    assert res["reference"] == REFERENCE and res["command"].endswith(str(tmp_path))
    for kind, by_name in res["table"].items():
        ref = by_name[REFERENCE]
        assert ref["of"] == 3  # scenes alternate PARK -> GOAL and random pairs
        # The complete planner solves exactly the solvable queries, by definition.
        assert ref["success"] == ref["of_solvable"] == ref["solvable"]
        for name, row in by_name.items():
            assert row["of"] == ref["of"] and row["solvable"] == ref["solvable"], (kind, name)
            assert row["of_solvable"] <= min(row["success"], row["solvable"])
    md = (tmp_path / "bench-success.md").read_text()
    assert md.startswith("# Planners' success rate (6 random scenes, seed 2")
    assert "| park-goal | improved |" in md and "Machine:" in md
    assert "| random | global-grid |" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv", [["--scenes", "0"], ["--seed", "-1"], ["--resolution", "nan"], ["--scenes", "x"]]
)
def test_bad_usage_exits_2_with_one_line(tmp_path, capsys, argv) -> None:
    with pytest.raises(SystemExit) as exc:
        main([*argv, "--out-dir", str(tmp_path)])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("python -m sim.bench.success: error:")
    assert not list(tmp_path.iterdir())
