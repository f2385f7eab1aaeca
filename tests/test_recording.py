"""Tests of sim.recording: the summary read back from a recording with known contents, cutting a
recording at a time, and damaged files (a run killed before it closed its file, a file cut short)
read as far as they go."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import rerun as rr

from bezier.paper import ARM, PARK
from elastic.errors import InputError
from sim import recording
from sim.record import Recorder

ROOT = Path(__file__).resolve().parents[1]


@dataclass
class FakeEvent:
    kind: str
    message: str
    time: float
    reason: str | None = None
    seconds: float | None = None


def known_recording(path: Path, ticks: int = 200, dt: float = 0.01) -> np.ndarray:
    """A recording with known metrics and events; returns the logged min clearances."""
    rec = rr.RecordingStream("test_review", recording_id="review")
    rec.save(path)
    rec.log("world", rr.Transform3D(scale=[1.0, -1.0, 1.0]), static=True)
    recorder = Recorder(rec, ARM, None, scalar_batch=37)
    t = np.arange(ticks) * dt
    clearance = 2.0 + np.cos(3.0 * t)  # minimum 1.0 at t = pi / 3
    events = {
        10: [FakeEvent("plan", "planned", 0.1)],
        50: [FakeEvent("strip_broken", "broken", 0.5), FakeEvent("fallback_planned", "f", 0.5)],
        120: [FakeEvent("hold", "holding", 1.2)],
    }
    for k in range(ticks):
        recorder.log_tick(
            k, t[k], np.array(PARK), events=events.get(k, ()),
            metrics={"min_clearance": clearance[k], "tick_ms": 0.5},
        )  # fmt: skip
    recorder.close()
    return clearance


def test_read_recording_known_contents(tmp_path):
    path = tmp_path / "known.rrd"
    clearance = known_recording(path)
    s = recording.read_recording(path)
    assert s.application_id == "test_review" and s.recording_id == "review"
    assert s.ticks == 200
    assert s.duration == pytest.approx(1.99, abs=1e-9)
    assert [e.kind for e in s.events] == ["plan", "strip_broken", "fallback_planned", "hold"]
    assert [e.time for e in s.events] == pytest.approx([0.1, 0.5, 0.5, 1.2])
    assert {e.level for e in s.events} == {"INFO", "WARN"}
    assert s.counts["strip_broken"] == 1 and s.counts["fallback_planned"] == 1
    np.testing.assert_allclose(s.clearance, clearance)
    np.testing.assert_allclose(s.clearance_time, np.arange(200) * 0.01, atol=1e-9)
    bins = s.clearance_bins(4)  # spans of 0.4975 s: brute-force minimum of each
    edges = np.linspace(0, 1.99, 5)
    t = np.arange(200) * 0.01
    for (t0, t1, m), lo, hi in zip(bins, edges[:-1], edges[1:], strict=True):
        sel = (t >= lo) & ((t < hi) | (hi == edges[-1]))
        assert (t0, t1) == pytest.approx((lo, hi)) and m == pytest.approx(clearance[sel].min())
    text = "\n".join(s.lines())
    assert "200 ticks" in text and "strip breaks 1" in text
    assert f"min clearance {clearance.min():.3f} at t = {t[np.argmin(clearance)]:.3f} s" in text


def test_trim_recording_keeps_static_and_cuts_time(tmp_path):
    path = tmp_path / "known.rrd"
    clearance = known_recording(path)
    cut = recording.trim_recording(path, 0.755, tmp_path / "cut.rrd")
    s = recording.read_recording(cut)
    assert s.duration == pytest.approx(0.75) and s.ticks == 76
    np.testing.assert_allclose(s.clearance, clearance[:76])
    assert [e.kind for e in s.events] == ["plan", "strip_broken", "fallback_planned"]
    assert "/world" in s.entities  # the static y-flip survives the cut
    assert "/world" in recording.read_recording(path).entities
    assert s.recording_id == "review"
    with pytest.raises(ValueError, match="finite"):
        recording.trim_recording(path, float("nan"), tmp_path / "x.rrd")


def test_a_file_without_its_footer_is_read_whole(tmp_path):
    """Cutting a few bytes removes only the footer: every tick is still there."""
    path = tmp_path / "known.rrd"
    clearance = known_recording(path)
    data = path.read_bytes()
    cut = tmp_path / "cut.rrd"
    cut.write_bytes(data[:-5])
    s = recording.read_recording(cut)
    assert s.note is not None and "no footer" in s.note
    assert s.ticks == 200 and s.recording_id == "review"
    np.testing.assert_allclose(s.clearance, clearance)
    assert s.lines()[1].startswith("note: ")


def test_a_file_cut_inside_a_message_keeps_the_messages_before_the_cut(tmp_path):
    path = tmp_path / "known.rrd"
    clearance = known_recording(path)
    data = path.read_bytes()
    cut = tmp_path / "cut.rrd"
    cut.write_bytes(data[: len(data) // 2])
    s = recording.read_recording(cut)
    assert s.note is not None and "cut short" in s.note
    assert 0 < s.ticks < 200
    # What is read is what was logged, from the start: a prefix of the run, values unchanged.
    n = len(s.clearance)
    assert 0 < n < 200
    np.testing.assert_allclose(s.clearance, clearance[:n])
    np.testing.assert_allclose(s.clearance_time, np.arange(n) * 0.01, atol=1e-9)


@pytest.mark.parametrize("content", [b"", b"RRF2", b"not a recording at all" * 10])
def test_an_unreadable_file_is_an_input_error(tmp_path, content):
    path = tmp_path / "bad.rrd"
    path.write_bytes(content)
    with pytest.raises(InputError, match=r"not a readable Rerun recording|holds no recording"):
        recording.read_recording(path)


def test_a_run_killed_with_sigkill_is_read_as_far_as_it_went(tmp_path):
    """A real run of the demo, killed while it records: what reached the file is summarised."""
    path = tmp_path / "killed.rrd"
    cmd = [sys.executable, "-m", "sim.dynamic", "--duration", "600", "--no-progress",
           "--save", str(path)]  # fmt: skip
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and proc.poll() is None:
            if path.is_file() and path.stat().st_size > 200_000:
                break
            time.sleep(0.1)
        assert proc.poll() is None, proc.stderr.read() if proc.stderr else ""
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(timeout=30)
    s = recording.read_recording(path)
    assert s.note is not None and ("no footer" in s.note or "cut short" in s.note)
    assert s.ticks > 0 and s.duration > 0 and len(s.clearance) > 0
    assert s.application_id == "elastic_dynamic"
