"""End-to-end tests of ``python -m sim.dynamic``: exit status, JSON, recording, bad flags."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from rerun.chunk import RrdReader

import sim.episode
from sim.dynamic import main
from tests.test_episode import JSON_KEYS, Blind

ROOT = Path(__file__).resolve().parents[1]


def test_cli_run_writes_summary_and_a_readable_recording(tmp_path, capsys):
    rrd, summary = tmp_path / "d.rrd", tmp_path / "s.json"
    argv = ["--obstacles", "moving", "--duration", "2", "--seed", "1", "--save", str(rrd)]
    assert main([*argv, "--summary", str(summary)]) == 0
    out = capsys.readouterr().out
    assert f"rerun {rrd}" in out and "real-time factor" in out and "legs completed" in out
    data = json.loads(summary.read_text())
    assert JSON_KEYS | {"recording"} <= set(data)
    assert data["recording"] == str(rrd) and data["ticks"] == 200 and data["contacts"] == 0
    assert data["sim_seconds"] == pytest.approx(2.0)
    schema = RrdReader(rrd).store().schema()
    assert {"tick", "sim_time"} <= {c.name for c in schema.index_columns()}
    entities = {c.entity_path for c in schema.component_columns()}
    assert {"/world/arm/links", "/world/obstacles/0", "/metrics/min_clearance", "/events"} <= (
        entities
    )


def test_no_record_writes_nothing(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    summary = tmp_path / "s.json"
    assert main(["--duration", "0.3", "--no-record", "--summary", str(summary)]) == 0
    out = capsys.readouterr().out
    assert "recording to" not in out and "--no-record" in out
    assert json.loads(summary.read_text())["recording"] is None
    assert not (tmp_path / "logs").exists()


def test_contact_gives_exit_status_1(tmp_path, monkeypatch, capsys):
    """An obstacle-blind controller in the crossing mode is hit (pymunk counts the contacts)."""
    monkeypatch.setitem(sim.episode.STRATEGIES, "elastic", Blind)
    summary = tmp_path / "s.json"
    argv = ["--obstacles", "crossing", "--n", "6", "--duration", "1.5", "--no-record"]
    assert main([*argv, "--summary", str(summary)]) == 1
    data = json.loads(summary.read_text())
    assert data["contacts"] > 0 and len(data["contact_events"]) == data["contacts"]


def test_ctrl_c_flushes_the_recording_and_prints_the_summary(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(
        sim.episode.STRATEGIES, "elastic", lambda a, g, c: Blind(a, g, c, interrupt_at=30)
    )
    rrd = tmp_path / "i.rrd"
    assert main(["--obstacles", "static", "--duration", "5", "--save", str(rrd)]) == 0
    out = capsys.readouterr().out
    assert "interrupted" in out and "30 ticks" in out
    entities = {c.entity_path for c in RrdReader(rrd).store().schema().component_columns()}
    assert "/world/arm/links" in entities


@pytest.mark.parametrize(
    "argv",
    [
        ["--rate", "0"],
        ["--rate", "abc"],
        ["--speed", "-1"],
        ["--duration", "-2"],
        ["--obstacles", "sideways"],
        ["--n", "-1"],
        ["--n", "500"],
        ["--obstacles", "crossing", "--speed", "0"],
        ["--polygons", "2"],
        ["--bogus"],
        ["--spawn", "--serve"],
    ],
)
def test_bad_flags_exit_2_with_one_line(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        main([*argv, "--no-record"])
    assert exc.value.code == 2
    captured = capsys.readouterr()
    lines = captured.err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("python -m sim.dynamic: error: ")
    assert captured.out == ""


def test_bad_flag_from_the_shell():
    proc = subprocess.run(
        [sys.executable, "-m", "sim.dynamic", "--rate", "-5"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr.splitlines() == [
        "python -m sim.dynamic: error: --rate must be finite and > 0 (Hz), got -5.0"
    ]
