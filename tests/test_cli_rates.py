"""``--max-joint-accel`` and ``--max-joint-jerk`` on the command lines (sim.dynamic, sim.bench):
bad values exit 2 with one line, the summary reports the violations, the recording plots the
joint accelerations and jerks."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from sim.bench.__main__ import main as bench_main
from sim.dynamic import main
from tests.test_record import read


@pytest.mark.parametrize(
    "argv, flag",
    [
        (["--max-joint-accel", "0"], "--max-joint-accel"),
        (["--max-joint-accel", "-1"], "--max-joint-accel"),
        (["--max-joint-accel", "nan"], "--max-joint-accel"),
        (["--max-joint-accel", "abc"], "--max-joint-accel"),
        (["--max-joint-jerk", "inf"], "--max-joint-jerk"),
        (["--max-joint-jerk", "-20"], "--max-joint-jerk"),
    ],
)
def test_bad_rate_limits_exit_2_with_one_line(argv: list[str], flag: str, capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["--duration", "0.5", *argv, "--no-record"])
    assert exc.value.code == 2
    captured = capsys.readouterr()
    lines = captured.err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("python -m sim.dynamic: error: ")
    assert flag in lines[0] and captured.out == ""


@pytest.mark.parametrize("argv", [["--max-joint-accel", "0"], ["--max-joint-jerk", "-1"]])
def test_bench_refuses_bad_rate_limits(argv: list[str], capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        bench_main([*argv, "--strategies", "elastic", "--episodes", "1"])
    assert exc.value.code == 2
    err = capsys.readouterr().err.splitlines()
    assert err[-1].startswith("python -m sim.bench: error: --max-joint-")


def test_limited_run_reports_violations_and_records_rates(tmp_path, capsys) -> None:
    summary, rrd = tmp_path / "s.json", tmp_path / "run.rrd"
    argv = ["--obstacles", "moving", "--duration", "2", "--latency", "none",
            "--max-joint-accel", "2", "--max-joint-jerk", "20", "--no-progress",
            "--summary", str(summary), "--save", str(rrd)]  # fmt: skip
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert re.search(r"rate-limit violations +0 accel, 0 jerk \(commands\)", out)
    data = json.loads(summary.read_text())
    assert data["accel_violations"] == 0 and data["jerk_violations"] == 0
    assert data["config"]["max_joint_accel"] == 2.0 and data["config"]["max_joint_jerk"] == 20.0
    rows = read(rrd)
    for name, limit in (("joint_accel", 2.0), ("joint_jerk", 20.0), ("joint_speed", 1.0)):
        values = [r["Scalars:scalars"][0] for r in rows[f"/metrics/{name}"] if not r["static"]]
        assert len(values) == data["ticks"]
        assert max(values) <= limit * (1 + 1e-6)
        assert max(values) > 0.5 * limit  # the arm used most of it
    assert np.isfinite(values).all()
