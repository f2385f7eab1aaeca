"""The paper benchmark (``python -m sim.bench.paper``): a tiny run writes full reports with the
paper's numbers beside ours; claims, targets and the planner contract on known data."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from bezier import paper
from elastic.errors import InputError
from elastic.geometry.scene import Circle, Scene
from elastic.planners.trajectory import Trajectory
from sim.bench import paper as bench
from sim.bench.paper.__main__ import main
from tests.oracle import path_collides


def test_quick_run_writes_json_and_markdown(tmp_path, capsys):
    json_path = tmp_path / "out" / "b.json"
    argv = [
        "--quick",
        "--no-ompl",
        "--out-dir",
        str(tmp_path),
        "--json",
        str(json_path),
    ]
    assert main(argv) == 0
    results = json.loads(json_path.read_text())
    assert results["config"]["repeats"] == 1
    assert results["config"]["resolutions_deg"] == [5, 20]
    assert set(results["scenes"]) == {"1a", "1b", "2a", "2b"}
    for name, per_res in results["scenes"].items():
        assert set(per_res) == {"5", "20"}
        for res, entry in per_res.items():
            bez, glob = paper.PAPER_TABLES[name][int(res)]
            assert entry["paper"]["bezier_s"] == bez
            assert entry["paper"]["global_s"] == glob
            assert math.isclose(entry["paper"]["global_over_bezier"], glob / bez)
            assert set(entry["ours"]) == {"bezier", "bezier_paper", "global_paper", "global"}
            for cell in entry["ours"].values():
                assert cell["runs"] == 1 and len(cell["times_s"]) == 1
                assert cell["times_s"][0] > 0
                assert 0 <= cell["successes"] <= 1
            b = entry["ours"]["bezier"]
            gp = entry["ours"]["global_paper"]
            if b["successes"] and gp["successes"]:
                want = gp["median_s"] / b["median_s"]
                assert math.isclose(entry["ratios"]["global_paper_over_bezier"], want)
            assert entry["ratios"]["ompl_over_bezier"] is None
    for key in ("platform", "cpu", "python", "numpy", "date"):
        assert results["machine"][key]
    assert len(results["claims"]["paper"]) == 4
    md = (tmp_path / "bench-paper.md").read_text()
    assert "Table 1a" in md and "Table 2b" in md and "84.8908" not in md  # 1 deg not run
    assert "3.4468" in md  # the paper's 1a global time at 5 deg, beside ours
    assert "Table 2b" in capsys.readouterr().out
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        assert any("plots skipped" in n for n in results["notes"])
    else:
        for png in ("bench-paper.png", "bench-paper-scenes.png"):
            assert (tmp_path / png).stat().st_size > 10_000


def _fake_results(times):
    """Results with given ``(scene, res) -> (bezier_s, global_paper_s)``, the paper's numbers."""
    scenes = {}
    for (name, res), (b, g) in times.items():
        pb, pg = paper.PAPER_TABLES[name][res]
        cell = {
            m: {"median_s": t, "successes": 1, "runs": 1, "times_s": [t], "errors": []}
            for m, t in (("bezier", b), ("global_paper", g), ("global", g), ("ompl", 20 * b))
        }
        scenes.setdefault(name, {})[str(res)] = {
            "paper": {"bezier_s": pb, "global_s": pg, "global_over_bezier": pg / pb},
            "ours": cell,
        }
    return {"scenes": scenes}


def test_claims_on_the_papers_own_tables_hold():
    times = {
        (s, r): paper.PAPER_TABLES[s][r] for s in paper.SCENARIOS for r in paper.RESOLUTIONS_DEG
    }
    results = _fake_results(times)
    verdicts = {c["claim"]: c["holds"] for c in bench.claims(results, "paper")}
    assert all(verdicts.values()), verdicts
    # Computed on "ours" with the paper's numbers substituted, the same verdicts come out.
    assert {c["claim"]: c["holds"] for c in bench.claims(results, "ours")} == verdicts


def test_claims_detect_violations():
    # Global linear (not quadratic) in 1/res and slower Bezier in one case.
    times = {}
    for s in paper.SCENARIOS:
        for r in paper.RESOLUTIONS_DEG:
            times[s, r] = (0.001, 0.1 / r)
    times["1a", 20] = (0.01, 0.005)
    verdicts = {c["claim"]: c for c in bench.claims(_fake_results(times), "ours")}
    faster, half, doubles, quad = verdicts.values()
    assert faster["holds"] is False and "1a@20" in faster["detail"]
    assert half["holds"] is True  # one case only
    assert doubles["holds"] is False  # equal Bezier times with one and four obstacles
    assert quad["holds"] is False


def test_targets_report_ratios_at_one_degree():
    times = {(s, 1): (0.001, 0.004) for s in paper.SCENARIOS}
    out = bench.targets(_fake_results(times))
    by_name = {t["target"].split(" (")[0]: t for t in out}
    assert by_name["Bezier at 1 deg <= 1/10 of ompl"]["holds"] is True  # ompl = 20 x Bezier
    assert by_name["default global at 1 deg <= ompl"]["holds"] is True  # 4 ms < 20 ms
    assert by_name["paper's global at 1 deg under 5 ms"]["holds"] is True
    assert "20" in by_name["Bezier at 1 deg <= 1/10 of ompl"]["detail"]


def test_contract_violation_catches_each_breach():
    scene = paper.SCENARIOS["1a"]
    good = Trajectory(np.linspace(paper.PARK, paper.GOAL, 46))
    assert bench.contract_violation(good, paper.PARK, paper.GOAL, 1.0, scene) is None
    short = Trajectory(good.configs[:-1])
    assert "goal" in bench.contract_violation(short, paper.PARK, paper.GOAL, 1.0, scene)
    late = Trajectory(good.configs[1:])
    assert "start" in bench.contract_violation(late, paper.PARK, paper.GOAL, 1.0, scene)
    # A whole turn of joint 1 at the end ends at the goal only modulo 2 pi: on the torus only.
    turned = Trajectory(np.vstack((good.configs, good.configs[-1] + [2 * np.pi, 0.0]))).resample(
        0.01
    )
    assert bench.contract_violation(turned, paper.PARK, paper.GOAL, 1.0, scene, wrap=True) is None
    assert "goal" in bench.contract_violation(turned, paper.PARK, paper.GOAL, 1.0, scene)
    assert "step" in bench.contract_violation(good, paper.PARK, paper.GOAL, 0.5, scene)
    blocked = Scene([Circle((-9.0, 9.5), 1.0)])  # the straight line's midpoint pose hits it
    straight = Trajectory(np.linspace(paper.PARK, paper.GOAL, 200))
    assert path_collides(paper.ARM, blocked, straight.configs)
    why = bench.contract_violation(straight, paper.PARK, paper.GOAL, 1.0, blocked)
    assert "certified" in why


def test_bad_arguments_raise_input_error_and_the_cli_exits_2(tmp_path, capsys):
    with pytest.raises(InputError, match="not in the paper"):
        bench.run(["1a"], [7], 1, use_ompl=False)
    with pytest.raises(InputError, match="unknown scenes"):
        bench.run(["3c"], [5, 20], 1, use_ompl=False)
    for argv, match in (
        (["--resolutions", "7", "--no-ompl", "--no-plots"], "not in the paper"),
        (["--scenes", "3c", "--quick", "--no-ompl"], "unknown scenes"),
        (["--resolutions", "5,x", "--no-ompl"], "--resolutions"),
    ):
        with pytest.raises(SystemExit) as exc:
            main([*argv, "--out-dir", str(tmp_path)])
        assert exc.value.code == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert match in err[-1] and "Traceback" not in "".join(err)
    assert not list(tmp_path.iterdir())  # nothing written for a run that was refused


def test_cell_reports_the_chosen_clock():
    cell = bench.Cell(times_s=[3.0, 1.0, 2.0], cpu_s=[0.5, 0.25, 4.0], ok=[True, True, False])
    wall, cpu = cell.to_json("wall"), cell.to_json("cpu")
    assert wall["median_s"] == 2.0 and cpu["median_s"] == 0.5
    assert wall["cpu_median_s"] == cpu["cpu_median_s"] == 0.5
    assert wall["successes"] == 2 and wall["runs"] == 3
    with pytest.raises(InputError, match="clock"):
        bench.run(["1a"], [20], 1, False, clock="gpu")
