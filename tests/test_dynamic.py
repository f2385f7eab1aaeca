"""End-to-end tests of ``python -m sim.dynamic``: exit status, JSON, recording, bad flags."""

from __future__ import annotations

import json
import math
import os
import select
import signal
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import pytest
from rerun.chunk import RrdReader

import sim.episode
from sim import schema
from sim.controller import EpisodeEvent
from sim.dynamic import main
from sim.recording import read_recording
from tests.test_episode import JSON_KEYS, Blind

ROOT = Path(__file__).resolve().parents[1]


def test_cli_run_writes_summary_and_a_readable_recording(tmp_path, capsys):
    rrd, summary = tmp_path / "d.rrd", tmp_path / "s.json"
    argv = ["--obstacles", "moving", "--duration", "2", "--seed", "1", "--save", str(rrd)]
    argv += ["--latency", "none"]  # deterministic: the machine's load cannot cause a contact
    assert main([*argv, "--summary", str(summary)]) == 0
    out = capsys.readouterr().out
    assert (
        f"python -m sim.review {rrd}" in out
        and "real-time factor" in out
        and "legs completed" in out
    )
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
    argv = ["--obstacles", "static", "--duration", "5", "--latency", "none", "--save", str(rrd)]
    assert main(argv) == 130  # latency none: one tick per step, so 30 steps are 30 ticks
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
        ["--latency", "soon"],
        ["--latency", "-0.5"],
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
        "python -m sim.dynamic: error: --rate must be finite and in (0, 1000] (Hz), got -5.0"
    ]


# ---------------------------------------------------------------------------------- issue 9
def usage_error(argv: list[str], capsys) -> str:
    """Run main(argv), expecting exit status 2 and one line on stderr; that line."""
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    captured = capsys.readouterr()
    lines = captured.err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("python -m sim.dynamic: error: "), captured.err
    assert captured.out == ""
    return lines[0]


@pytest.mark.parametrize(
    "argv, flag",
    [
        (["--resolution", "1e-9"], "--resolution"),
        (["--resolution", "120"], "--resolution"),
        (["--speed", "1.7e308"], "--speed"),
        (["--rate", "1e6"], "--rate"),
        (["--duration", "1e308"], "--duration"),
    ],
)
def test_values_past_the_documented_limits_exit_2(argv, flag, capsys):
    # --duration 0.5 keeps a run short if a check is missing.
    assert flag in usage_error(["--duration", "0.5", *argv, "--no-record"], capsys)


def test_unwritable_outputs_are_refused_before_the_run(tmp_path, capsys):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    for flag in ("--summary", "--save"):
        for target in (blocker / "out", tmp_path):  # under a file; a folder itself
            line = usage_error(["--duration", "0.5", flag, str(target)], capsys)
            assert flag in line and str(target) in line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a-file"]  # nothing written


def test_connect_needs_a_rerun_url(capsys):
    line = usage_error(["--duration", "0.5", "--connect", "notaurl"], capsys)
    assert "--connect" in line and "rerun+http://" in line


def test_help_shows_every_default(capsys):
    from tests.test_review import option_helps

    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    entries = option_helps(capsys.readouterr().out)
    assert {"--obstacles", "--n", "--speed", "--rate", "--save", "--bind"} <= set(entries)
    for flag, text in entries.items():
        if flag != "-h":
            assert "default" in text, text
    assert "(default: moving)" in entries["--obstacles"]
    assert "(default: measured)" in entries["--latency"]
    assert "at most 1000" in entries["--rate"] and "at most 50" in entries["--speed"]


def test_recording_is_named_after_the_mode_and_the_last_line_says_how_to_review_it(
    tmp_path, monkeypatch, capsys
):
    monkeypatch.chdir(tmp_path)
    assert main(["--obstacles", "static", "--duration", "0.3"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert (tmp_path / "logs" / "dynamic-static.rrd").is_file()
    assert not (tmp_path / "logs" / "dynamic.rrd").exists()
    assert lines[-1] == "review it: python -m sim.review logs/dynamic-static.rrd"
    assert not any("rerun logs" in line for line in lines)


class OccupiedGoal(Blind):
    """Waits at the start while 'the goal is occupied' for 30 ticks, saying so once (as the
    Replanner's goal_occupied event does), then goes."""

    def step(self, q_now, scene, dt):
        self.ticks += 1
        if self.ticks <= 30:
            events = [EpisodeEvent("goal_occupied", "goal occupied, waiting for obstacle 0")]
            events = events if self.ticks == 1 else []
            return SimpleNamespace(q=q_now, qdot=0 * q_now, events=events, clearance=math.nan)
        return super().step(q_now, scene, dt)


def test_an_occupied_goal_is_said_once_calmly(monkeypatch, capsys):
    monkeypatch.setitem(sim.episode.STRATEGIES, "elastic", OccupiedGoal)
    assert main(["--obstacles", "static", "--duration", "2", "--legs", "1", "--no-record"]) == 0
    out = capsys.readouterr().out
    assert out.count("goal occupied, waiting") == 1
    assert schema.event_level("goal_occupied") == "INFO"


def read_until(proc: subprocess.Popen, prefix: str, timeout: float = 60) -> str:
    """Lines of the child's stdout until one starts with ``prefix`` (that line)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            break
        if line.startswith(prefix):
            return line
    raise AssertionError(f"no line starting with {prefix!r}")


def read_progress(proc: subprocess.Popen, timeout: float = 60) -> str:
    """Read the child's stderr (raw) up to the first line of its progress bar, which the loop
    draws after its first ticks (``--progress``): from then on ticks are recorded and a Ctrl-C
    ends the loop between ticks. Returns what was read; ``timeout`` only guards a hang."""
    fd, got = proc.stderr.fileno(), b""
    deadline = time.monotonic() + timeout
    while b"% t=" not in got:
        assert time.monotonic() < deadline and proc.poll() is None, got
        if select.select([fd], [], [], 1.0)[0]:
            got += os.read(fd, 4096)
    return got.decode()


def processes_with(marker: str) -> list[int]:
    """Pids of the processes whose command line contains ``marker`` (a forked planner process
    has its parent's command line)."""
    pids = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                if marker.encode() in (entry / "cmdline").read_bytes():
                    pids.append(int(entry.name))
            except OSError:  # gone meanwhile
                pass
    return pids


def test_ctrl_c_exits_130_with_recording_and_summary_marked_interrupted(tmp_path):
    """A real SIGINT to a real run: the recording is closed (footer) and says so, the summary
    JSON is written with interrupted = true, the exit status is 130, and the planner processes
    of its replanners (measured latency: plans beside the loop) are gone."""
    rrd, summary = tmp_path / "run.rrd", tmp_path / "s.json"
    cmd = [sys.executable, "-m", "sim.dynamic", "--duration", "600", "--progress",
           "--save", str(rrd), "--summary", str(summary)]  # fmt: skip
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)  # fmt: skip
    try:
        read_until(proc, "recording to")
        early = read_progress(proc)  # inside the loop
        deadline = time.monotonic() + 60.0
        while len(processes_with(str(summary))) < 2 and time.monotonic() < deadline:
            time.sleep(0.2)
        assert len(processes_with(str(summary))) >= 2  # the run and its planner process
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
        err = early + err
    finally:
        proc.kill()
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    assert "interrupted" in out
    data = json.loads(summary.read_text())
    assert data["interrupted"] is True and 0 < data["ticks"] < 60000
    s = read_recording(rrd)
    assert s.note is None  # closed properly: the file has its footer
    assert s.counts["interrupted"] == 1 and s.ticks == data["ticks"]
    assert data["latency"] == "measured"
    assert processes_with(str(summary)) == []


def test_output_into_a_closed_pipe_ends_quietly(tmp_path):
    """``python -m sim.dynamic | head -1``: no BrokenPipeError, the run's own exit status (0:
    no contact), and a complete recording."""
    rrd = tmp_path / "run.rrd"
    cmd = [sys.executable, "-m", "sim.dynamic", "--duration", "2", "--latency", "none",
           "--save", str(rrd)]  # fmt: skip
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)  # fmt: skip
    try:
        first = proc.stdout.readline()
        proc.stdout.close()  # head -1 has what it wanted
        err = proc.stderr.read()
        proc.wait(timeout=60)
    finally:
        proc.kill()
    assert first.startswith("recording to")
    assert proc.returncode == 0, err
    assert err == ""
    assert read_recording(rrd).note is None


def test_sigterm_still_closes_the_recording(tmp_path):
    rrd = tmp_path / "run.rrd"
    cmd = [sys.executable, "-m", "sim.dynamic", "--duration", "600", "--progress",
           "--save", str(rrd)]  # fmt: skip
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)  # fmt: skip
    try:
        read_until(proc, "recording to")
        early = read_progress(proc)  # inside the loop: ticks are recorded
        proc.terminate()
        _, err = proc.communicate(timeout=60)
        err = early + err
    finally:
        proc.kill()
    assert proc.returncode == 143, err
    assert "Traceback" not in err
    s = read_recording(rrd)
    assert s.note is None and s.ticks > 0  # the footer was written


def test_spawn_without_a_display_exits_2_with_one_line(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    proc = subprocess.run(
        [sys.executable, "-m", "sim.dynamic", "--spawn", "--duration", "0.5"],
        cwd=tmp_path, env={**env, "PYTHONPATH": str(ROOT)}, capture_output=True, text=True,
        timeout=60,
    )  # fmt: skip
    assert proc.returncode == 2 and proc.stdout == ""
    (line,) = proc.stderr.splitlines()
    assert "display" in line and "--serve" in line and "sim.review" in line


# --------------------------------------------------------------------------------- issue 12
@pytest.mark.parametrize(
    "argv, flag",
    [
        (["--arm", "4link"], "--arm"),
        (["--arm", "8,x,4"], "--arm"),
        (["--arm", "8,0"], "--arm"),
        (["--link-radius", "-0.1"], "--link-radius"),
        (["--link-radius", "0.1,0.1,0.1"], "--link-radius"),
        (["--link-radius", "thin"], "--link-radius"),
        (["--limits=-1:1"], "--limits"),
        (["--limits=1:-1,:"], "--limits"),
        (["--limits=a:b,:"], "--limits"),
        (["--limits=0:0.5,:"], "--limits"),  # PARK's first joint (pi/2) is outside
        (["--arm", "3link", "--limits=-3:3,-2:2"], "--limits"),
    ],
)
def test_bad_arm_options_exit_2_with_one_line(argv, flag, capsys):
    assert flag in usage_error(["--duration", "0.5", *argv, "--no-record"], capsys)


def test_a_preset_arm_runs_and_reports_its_limit_violations(tmp_path, capsys):
    summary = tmp_path / "s.json"
    argv = ["--arm", "3link", "--obstacles", "static", "--n", "2", "--duration", "1",
            "--latency", "none", "--no-record", "--summary", str(summary)]  # fmt: skip
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "arm 3link" in out and "joint-limit violations  0 ticks" in out
    data = json.loads(summary.read_text())
    assert data["limit_violations"] == 0 and data["config"]["arm"] == "3link"
