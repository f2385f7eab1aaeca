"""The campaign benchmark: a tiny campaign's JSON, executor independence, baseline controllers."""

from __future__ import annotations

import itertools
import json
import math
from pathlib import Path

import numpy as np
import pytest

from bezier.paper import GOAL, PARK
from elastic.arm import PlanarArm
from elastic.errors import UnknownOptionError
from elastic.scene import Scene
from sim import bench
from sim.episode import EpisodeConfig
from sim.strategies import STRATEGIES, OpenLoop, ReplanFromScratch, make_factory, step_along

TINY = [
    "--strategies",
    "elastic,open-loop",
    "--modes",
    "moving",
    "--counts",
    "2",
    "--speeds",
    "1.5",
    "--episodes",
    "2",
    "--duration",
    "4",
    "--no-plots",
]


@pytest.fixture(scope="module")
def campaigns(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, dict]:
    out = tmp_path_factory.mktemp("bench")
    docs = []
    for kind, extra in (("serial", []), ("process", ["--workers", "2"])):
        path = out / f"{kind}.json"
        argv = [*TINY, "--executor", kind, *extra, "--out-dir", str(out), "--json", str(path)]
        with open(out / f"{kind}.txt", "w") as stream:
            assert bench.main(argv, stream=stream) == 0
        docs.append(json.loads(path.read_text()))
    assert (out / "bench-campaign.md").read_text().startswith("# Campaign benchmark")
    return docs[0], docs[1]


def test_tiny_campaign_json_has_the_keys(campaigns: tuple[dict, dict]) -> None:
    doc = campaigns[0]
    assert set(doc["strategies"]) == {"elastic", "open-loop"}
    for name, m in doc["strategies"].items():
        for key in ("success_rate", "contacts", "episodes", "tick_ms_p50", "tick_ms_p99"):
            assert key in m, (name, key)
        assert m["episodes"] == 2
        assert 0.0 <= m["success_rate"] <= 1.0
        assert m["tick_ms_p50"] <= m["tick_ms_p99"]
    rows = doc["rows"]
    assert {(r["strategy"], r["mode"], r["n_obstacles"], r["speed"]) for r in rows} == {
        ("elastic", "moving", 2, 1.5),
        ("open-loop", "moving", 2, 1.5),
    }
    # Independent recount of the success rate from the per-episode records.
    for name, m in doc["strategies"].items():
        eps = [e for e in doc["episodes"] if e["strategy"] == name]
        ok = [e["goals_reached"] >= bench.LEGS and e["contacts"] == 0 for e in eps]
        assert m["success_rate"] == pytest.approx(sum(ok) / len(ok))
        assert m["contacts"] == sum(e["contacts"] for e in eps)
        assert sorted(e["seed"] for e in eps) == [0, 1]
    assert [t["name"] for t in doc["targets"]]


def test_serial_and_process_executors_give_the_same_results(
    campaigns: tuple[dict, dict],
) -> None:
    serial, parallel = campaigns
    assert serial["meta"]["executor"] == "serial" and parallel["meta"]["executor"] == "process"
    for doc in (serial, parallel):
        doc["meta"].pop("executor")
        doc["meta"].pop("workers")
    assert bench.strip_wall(serial) == bench.strip_wall(parallel)
    assert "wall_clock" not in bench.strip_wall(serial)


def test_step_along_is_the_farthest_path_point_in_the_ball() -> None:
    rng = np.random.default_rng(3)
    for _ in range(50):
        # Monotone in every joint, so the path leaves the ball around its start only once.
        path = np.cumsum(rng.uniform(0.0, 0.2, (12, 2)) * rng.choice([-1, 1], 2), axis=0)
        q0 = path[0].copy()
        limit = float(rng.uniform(0.01, 0.5))
        q = step_along(path, q0, limit)
        assert np.max(np.abs(q - q0)) <= limit + 1e-12
        # Brute force: dense samples of the path; the last one inside the ball.
        t = np.linspace(0, 1, 2001)[:, None]
        dense = np.vstack([a + t * (b - a) for a, b in itertools.pairwise(path)])
        inside = np.flatnonzero(np.max(np.abs(dense - q0), axis=1) <= limit)
        if inside.size:
            far = dense[inside[-1]]
            assert np.max(np.abs(q - far)) < 2e-3
            # q lies on the path.
            assert np.min(np.max(np.abs(dense - q), axis=1)) < 2e-3


def test_step_along_makes_progress_from_a_point_just_past_the_first_row() -> None:
    """The plan was made a tick ago: the arm is one full step along its first segment, so the
    first row is at exactly ``limit`` (or a rounding error beyond). The step goes on along the
    path, never back to the first row (the replanning baselines used to oscillate there)."""
    path = np.array([[0.0, 0.0], [0.085, -0.054], [0.3, -0.2]])
    limit = 0.01
    q = np.zeros(2)
    for _ in range(20):
        nxt = step_along(path, q, limit)
        assert np.max(np.abs(nxt - q)) <= limit + 1e-12
        assert nxt[0] > q[0] + 0.5 * limit  # forward along the path (joint 0 increases)
        q = nxt


def test_open_loop_follows_its_timed_plan_to_the_goal() -> None:
    arm = PlanarArm((10.0, 7.0), link_radius=0.1)
    planner = make_factory("open-loop")(arm, np.array(GOAL), EpisodeConfig()).planner
    ctrl = OpenLoop(arm, GOAL, planner, max_joint_speed=1.0)
    q, dt, scene = np.array(PARK), 0.01, Scene([])
    steps = 0
    while not ctrl.done and steps < 500:
        cmd = ctrl.step(q, scene, dt)
        assert np.max(np.abs(cmd.q - q)) <= dt * 1.0 + 1e-12
        q, steps = cmd.q, steps + 1
    assert ctrl.done
    # The plan is timed at 1 rad/s in its fastest joint: it ends after its last time stamp.
    times = ctrl.trajectory.times
    assert times is not None
    assert steps == pytest.approx(math.ceil(times[-1] / dt) + 1, abs=2)
    assert np.allclose(q, GOAL, atol=1e-3)


def test_replan_from_scratch_plans_on_its_schedule_and_holds_without_plan() -> None:
    arm = PlanarArm((10.0, 7.0), link_radius=0.1)

    class Failing:
        def plan(self, start, goal, scene):
            from elastic.errors import PlanningError

            raise PlanningError("no path")

    ctrl = ReplanFromScratch(arm, GOAL, Failing(), 1.0, replan_interval=0.05)
    q = np.array(PARK)
    for _ in range(20):
        cmd = ctrl.step(q, Scene([]), 0.01)
        assert cmd.mode == "hold" and np.array_equal(cmd.q, q)
    assert ctrl.plans == 4 and ctrl.plan_failures == 4 and ctrl.holds == 1
    assert len(ctrl.plan_ms) == 4


def test_unknown_strategy_is_refused() -> None:
    with pytest.raises(UnknownOptionError, match="replan-global"):
        make_factory("nope")
    assert set(STRATEGIES) >= {"elastic", "open-loop", "replan-ompl"}


def test_bad_usage_exits_2(tmp_path: Path) -> None:
    with pytest.raises(SystemExit) as exc:
        bench.main(["--strategies", "nope", "--out-dir", str(tmp_path)])
    assert exc.value.code == 2


def test_reason_class_elides_configurations_and_decimals_only() -> None:
    a = "goal configuration [2.356194490, 1.57] is in collision: clearance -0.4057 <= margin 0"
    b = "goal configuration [1.5, 0.78] is in collision: clearance -1.2e-05 <= margin 0"
    assert bench.reason_class(a) == bench.reason_class(b)
    assert bench.reason_class(a).startswith("goal configuration [...] is in collision: clearance x")
    grid = "no path at resolution 5 deg (72x72 grid, margin 0)"
    assert bench.reason_class(grid) == grid  # integers are part of the reason
