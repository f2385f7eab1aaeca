"""Every preset arm end to end: ``python -m sim.dynamic --arm NAME --obstacles moving`` runs a
short episode, exits 0, writes a sane summary and a recording whose arm is that preset's.

The recording is read back independently (every row of the ``.rrd``,
:func:`tests.test_record.read`): every frame draws the preset's n links as a chain from the base
with the preset's lengths, and the first frame is one tick's motion from the shuttle's PARK, so a
recording of another arm, or of fewer links, fails.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from elastic.geometry.arm import PRESETS
from sim.arms import make_arm, shuttle_ends
from sim.dynamic import main
from sim.recording import read_recording
from tests.test_episode import JSON_KEYS
from tests.test_record import read

DURATION, RATE = 1.0, 100.0
TICKS = round(DURATION * RATE)


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_a_preset_runs_moving_obstacles_and_records_itself(name, tmp_path, capsys):
    rrd, summary = tmp_path / f"{name}.rrd", tmp_path / f"{name}.json"
    argv = ["--arm", name, "--obstacles", "moving", "--duration", str(DURATION),
            "--rate", str(RATE), "--latency", "none", "--no-progress",
            "--save", str(rrd), "--summary", str(summary)]  # fmt: skip
    assert main(argv) == 0  # no contact
    assert f"python -m sim.review {rrd}" in capsys.readouterr().out

    data = json.loads(summary.read_text())
    assert JSON_KEYS | {"limit_violations", "self_collisions", "recording"} <= set(data)
    assert data["config"]["arm"] == name and data["config"]["mode"] == "moving"
    assert data["recording"] == str(rrd) and not data["interrupted"]
    assert data["ticks"] == TICKS and data["sim_seconds"] == pytest.approx(DURATION)
    assert data["contacts"] == 0 and data["legs"] >= 1
    assert data["limit_violations"] == 0 and data["self_collisions"] == 0
    assert math.isfinite(data["min_clearance"]) and data["min_clearance"] > 0
    assert 0 < data["tick_ms_p50"] <= data["tick_ms_p99"] < math.inf
    assert math.isfinite(data["path_length"]) and data["path_length"] >= 0

    arm = make_arm(name)
    park, _ = shuttle_ends(name, arm)
    assert read_recording(rrd).ticks == TICKS
    frames = [r for r in read(rrd)["/world/arm/links"] if not r["static"]]
    assert frames and all(len(r["LineStrips2D:strips"]) == arm.n for r in frames)
    links = np.array([r["LineStrips2D:strips"] for r in frames])  # (F, n, 2, 2)
    np.testing.assert_allclose(links[:, 0, 0], 0.0, atol=1e-4)  # the base
    np.testing.assert_allclose(links[:, 1:, 0], links[:, :-1, 1], atol=1e-4)  # a chain
    d = links[:, :, 1] - links[:, :, 0]
    np.testing.assert_allclose(
        np.hypot(d[..., 0], d[..., 1]), np.broadcast_to(arm.lengths, d.shape[:2]), rtol=1e-4
    )
    # The first frame is one tick after PARK: no joint moved more than its speed limit allows.
    theta = np.arctan2(d[0, :, 1], d[0, :, 0])
    q0 = np.diff(theta, prepend=0.0)
    step = np.angle(np.exp(1j * (q0 - park)))
    assert np.all(np.abs(step) <= 1.0 / RATE + 1e-4)  # --max-joint-speed 1 rad/s (the default)
