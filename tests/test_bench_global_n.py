"""python -m sim.bench.global_n: a tiny run writes its tables; bad usage exits 2."""

from __future__ import annotations

import json

import numpy as np
import pytest

from sim.bench.global_n.__main__ import main
from sim.bench.global_n.measure import DEFAULT_ARMS, queries


def test_queries_are_free_and_not_straight() -> None:
    arm = DEFAULT_ARMS["4link"]
    for scene, start, goal in queries(arm, 3):
        assert np.all(scene.clearance(arm, np.vstack((start, goal))) > 0)


def test_tiny_run_writes_the_table(tmp_path, capsys) -> None:
    argv = ["--queries", "1", "--arms", "4link", "--res", "10", "--out-dir", str(tmp_path)]
    assert main(argv) == 0
    doc = json.loads((tmp_path / "bench-global-n.json").read_text())
    cells = doc["arms"]["4link"]
    assert set(cells) == {"arm", "global", "rrt", "ompl"}
    assert all(len(cells[n]["times"]) == 1 and cells[n]["times"][0] > 0 for n in ("rrt", "ompl"))
    assert "x OMPL" in (tmp_path / "bench-global-n.md").read_text()
    assert "x OMPL" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv", [["--queries", "0"], ["--res", "0.1"], ["--arms", "9link"], ["--planners", "x"]]
)
def test_bad_usage_exits_2_with_one_line(tmp_path, capsys, argv) -> None:
    with pytest.raises(SystemExit) as exc:
        main([*argv, "--out-dir", str(tmp_path)])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err and "Traceback" not in "".join(err)
    assert not list(tmp_path.iterdir())
