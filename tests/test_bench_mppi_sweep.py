"""The MPPI tuning sweep (``python -m sim.bench.mppi_sweep``): a tiny run, its table, bad usage."""

from __future__ import annotations

import io
import json
from pathlib import Path

import pytest

from sim.bench.mppi_sweep import main

TINY = ["--modes", "moving", "--counts", "2", "--speeds", "1", "--episodes", "2",
        "--duration", "2", "--executor", "serial", "--base", "samples=16"]  # fmt: skip


def test_a_tiny_sweep_compares_each_variant_with_the_base(tmp_path: Path) -> None:
    out = io.StringIO()
    argv = [*TINY, "--vary", "certify=false", "--out-dir", str(tmp_path)]
    assert main(argv, stream=out) == 0
    doc = json.loads((tmp_path / "mppi-sweep.json").read_text())
    assert [v["variant"] for v in doc["variants"]] == ["base", "certify=False"]
    assert doc["base"] == {"samples": 16}
    assert doc["wall_clock"]["command"] == " ".join(["python -m sim.bench.mppi_sweep", *argv])
    assert doc["wall_clock"]["git_commit"] is None or len(doc["wall_clock"]["git_commit"]) >= 7
    for v in doc["variants"]:
        mine = [e for e in doc["episodes"] if e["label"] == v["variant"]]
        assert v["episodes"] == len(mine) == 2
        assert v["successes"] == sum(e["success"] for e in mine)
        assert v["success_ci"][0] <= v["successes"] / 2 <= v["success_ci"][1]
        assert sorted(e["seed"] for e in mine) == [1000, 1001]  # held out from the report
    base = doc["variants"][0]
    assert base["better_than_base"] == base["worse_than_base"] == 0 and base["p_vs_base"] == 1
    assert "| certify=False |" in out.getvalue()


BAD = [
    ["--vary", "nope=1"],
    ["--vary", "samples"],
    ["--vary", "certify=yes"],
    ["--base", "samples=2"],
    ["--vary", "max_joint_speed=2"],
]


@pytest.mark.parametrize("bad", BAD)
def test_bad_usage_exits_2(bad: list[str], tmp_path: Path) -> None:
    with pytest.raises(SystemExit) as exc:
        main([*TINY, *bad, "--out-dir", str(tmp_path)])
    assert exc.value.code == 2
