"""The tick benchmark (``python -m sim.bench.tick``) and its scenes: a tiny run writes the
reports; scene and helper facts."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from bezier.paper import ARM, GOAL, PARK
from elastic.planners.certify import certify_path
from elastic.planners.trajectory import Trajectory
from sim.bench import tick as bench
from sim.bench.tick.__main__ import main
from sim.bench.tick.scenes import drifting_circles, path_configs, resample_to, straight_strip
from tests.oracle import path_collides


def test_tiny_run_writes_json_and_markdown(tmp_path, capsys):
    json_path = tmp_path / "sub" / "b.json"
    argv = ["--quick", "--no-ompl", "--nodes", "10,20", "--obstacles", "1,4", "--ticks", "6"]
    argv += ["--out-dir", str(tmp_path), "--json", str(json_path), "--no-plots", "--no-profile"]
    assert main(argv) == 0
    results = json.loads(json_path.read_text())
    assert results["config"]["ticks"] == 6 and results["config"]["dt_s"] == 1e-3
    assert set(results["cells"]) == {"M1_N10", "M1_N20", "M4_N10", "M4_N20"}
    for cell in results["cells"].values():
        for what in ("strip", "replanner"):
            entry = cell[what]
            assert entry["n"] == 6
            assert 0 < entry["p50_us"] <= entry["p99_us"] <= entry["max_us"]
        # The node count is held: no removal, insertions only.
        assert cell["strip"]["mean_nodes"] >= cell["nodes"]
        assert set(cell["planners"]) <= {"global_5", "global_1"}
        assert "ompl_5" not in cell["planners"]
    assert "global_1" in results["cells"]["M4_N10"]["planners"]
    assert "global_1" not in results["cells"]["M1_N10"]["planners"]
    for key in ("platform", "cpu", "python", "numpy", "date"):
        assert results["machine"][key]
    ratio_targets = [t for t in results["targets"] if "OMPL" in t["name"]]
    assert ratio_targets and all(t["holds"] is None for t in ratio_targets)
    assert all("OMPL p50 / 20" in t["name"] for t in ratio_targets)
    strip = [t for t in results["targets"] if "ElasticStrip.update p99" in t["name"]]
    assert [t["name"] for t in strip] == ["M=4, N=20: ElasticStrip.update p99 < 0.5 ms"]
    p99 = results["cells"]["M4_N20"]["strip"]["p99_us"]
    assert strip[0]["holds"] == (p99 < 500.0)
    md = (tmp_path / "bench-tick.md").read_text()
    assert "Targets" in md and "Replanner.step" in md
    assert "Targets" in capsys.readouterr().out


def test_loglog_slope_known_answers():
    x = [10.0, 20.0, 50.0, 100.0]
    assert math.isclose(bench.loglog_slope(x, [3 * v for v in x]), 1.0)
    assert math.isclose(bench.loglog_slope(x, [v**2 for v in x]), 2.0)
    assert math.isclose(bench.loglog_slope(x, [5.0] * 4), 0.0, abs_tol=1e-12)
    assert bench.loglog_slope([10.0], [1.0]) is None
    assert bench.loglog_slope([10.0, 20.0], [None, 1.0]) is None


def test_summary_percentiles():
    s = bench.summary(list(range(1000, 101_000, 1000)), [0] * 100)
    assert math.isclose(s["p50_us"], np.percentile(np.arange(1, 101), 50))
    assert s["max_us"] == 100.0 and s["n"] == 100


@pytest.mark.parametrize("nodes", [2, 10, 57, 200])
def test_straight_strip_has_exactly_n_rows(nodes):
    traj = straight_strip(PARK, GOAL, nodes)
    assert len(traj) == nodes
    np.testing.assert_array_equal(traj.start, PARK)
    np.testing.assert_array_equal(traj.end, GOAL)
    steps = np.max(np.abs(np.diff(traj.configs, axis=0)), axis=1)
    np.testing.assert_allclose(steps, (math.pi / 4) / (nodes - 1))


def test_resample_to_keeps_rows_and_hits_the_count():
    rows = np.array([[0.0, 0.0], [0.3, 0.1], [0.35, 0.6], [1.0, 0.6]])
    traj = Trajectory(rows)
    for nodes in (10, 33, 100):
        out = resample_to(traj, nodes)
        assert nodes - (len(rows) - 1) <= len(out) <= nodes
        assert out.max_step <= traj.max_step
        for r in rows:  # every original row is kept
            assert np.min(np.max(np.abs(out.configs - r), axis=1)) < 1e-12
    assert resample_to(traj, 3) is traj


@pytest.mark.parametrize("count", [1, 4, 20])
def test_scenes_keep_the_straight_path_free_while_moving(count):
    world = drifting_circles(count, seed=3)
    assert len(world.radii) == count
    path = path_configs(60)
    for t in np.linspace(0.0, 2.5, 6):  # more than one orbit period (2 pi 0.5 / 1.5 = 2.1 s)
        scene = world.scene(float(t))
        assert not path_collides(ARM, scene, path)
        assert certify_path(ARM, scene, straight_strip(PARK, GOAL, 20).configs).ok
        # Inside the influence distance (3.0) somewhere: forces are active.
        assert scene.clearance(ARM, path).min() < 3.0
        np.testing.assert_allclose(scene.speeds, 1.5)


def test_scene_velocity_is_the_derivative_of_the_motion():
    world = drifting_circles(5, seed=1)
    h = 1e-6
    for t in (0.0, 0.7, 1.9):
        c_plus, _ = world.state(t + h)
        c_minus, _ = world.state(t - h)
        _, vel = world.state(t)
        np.testing.assert_allclose((c_plus - c_minus) / (2 * h), vel, atol=1e-6)
    a, b = drifting_circles(5, seed=1), drifting_circles(5, seed=1)
    np.testing.assert_array_equal(a.centers, b.centers)
    assert not np.array_equal(a.centers, drifting_circles(5, seed=2).centers)


def test_profile_cell_reports_hot_spots():
    prof = bench.profile_cell(4, 10, 3, 1e-3, 0, top=5)
    assert len(prof["top_own"]) == 5
    own = [r["own_us_per_tick"] for r in prof["top_own"]]
    assert own == sorted(own, reverse=True) and own[0] > 0


@pytest.mark.parametrize(
    "argv",
    [["--nodes", "1"], ["--obstacles", "0"], ["--ticks", "0"], ["--dt-ms", "nan"], ["--nodes", ""]],
)
def test_bad_usage_exits_2_with_one_line(tmp_path, capsys, argv):
    with pytest.raises(SystemExit) as exc:
        main([*argv, "--out-dir", str(tmp_path)])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("python -m sim.bench.tick: error:")
    assert not list(tmp_path.iterdir())
