"""The n-link Bezier benchmark (``python -m sim.bench.bezier_n``): its queries are what it says,
a tiny run writes the report, bad usage exits 2."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("ompl")

from elastic.planners.certify import certify_path
from sim.bench.bezier_n import arm_for, queries
from sim.bench.bezier_n.__main__ import main


def test_queries_are_blocked_clear_and_seeded() -> None:
    arm = arm_for("3link")
    a = queries(arm, 2, seed=3, resolution_deg=5.0, solvable_limit=2.0)
    b = queries(arm, 2, seed=3, resolution_deg=5.0, solvable_limit=2.0)
    assert len(a) == 2
    for (q0, q1, scene), (r0, r1, _) in zip(a, b, strict=True):
        np.testing.assert_array_equal(q0, r0)
        np.testing.assert_array_equal(q1, r1)
        assert len(scene) == 4
        assert np.all(scene.clearance(arm, np.stack((q0, q1))) > 0)
        assert not certify_path(arm, scene, np.stack((q0, q1))).ok  # something to plan


def test_tiny_run_writes_the_report(tmp_path, capsys) -> None:
    argv = ["--arms", "3link", "--repeats", "1", "--queries", "1", "--time-limit", "2",
            "--solvable-limit", "2", "--out-dir", str(tmp_path)]  # fmt: skip
    assert main(argv) == 0
    text = (tmp_path / "bench-bezier-n.md").read_text()
    assert "Bezier / OMPL" in text and "3link" in text
    res = json.loads((tmp_path / "bench-bezier-n.json").read_text())
    cells = res["arms"]["3link"]["cells"]
    assert len(cells["bezier"]) == len(cells["ompl"]) == 1
    assert capsys.readouterr().out.startswith("# n-link Bezier")


@pytest.mark.parametrize(
    "argv", [["--repeats", "0"], ["--arms", "9link"], ["--time-limit", "-1"], ["--queries", "x"]]
)
def test_bad_usage_exits_2(argv, capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    assert "error:" in capsys.readouterr().err.strip().splitlines()[-1]  # one line says why
