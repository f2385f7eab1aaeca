"""Smoke tests of ``python -m sim.dynamic``: a short run reaches the goal and records a file."""

from __future__ import annotations

import numpy as np
from rerun.chunk import RrdReader

from sim.dynamic import build_parser, main, run


def test_short_static_run_reaches_goal_and_turns(tmp_path):
    path = tmp_path / "d.rrd"
    args = build_parser().parse_args(
        ["--obstacles", "static", "--n", "3", "--duration", "2.5", "--save", str(path)]
    )
    summary = run(args)
    assert summary.ticks == 250 and np.isclose(summary.sim_time, 2.5)
    assert summary.goals_reached >= 1
    assert summary.contacts == 0 and summary.min_clearance > 0
    schema = RrdReader(path).store().schema()
    entities = {c.entity_path for c in schema.component_columns()}
    assert {"/world/arm/links", "/world/strip/configs", "/events"} <= entities


def test_main_no_record(capsys):
    assert main(["--obstacles", "moving", "--duration", "0.3", "--no-record"]) == 0
    out = capsys.readouterr().out
    assert "ticks 30" in out and "recording to" not in out
