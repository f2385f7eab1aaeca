"""The fabrics strategy (:mod:`sim.bench.strategies.fabrics_peer` and its worker).

Two kinds of tests:

- without the fabrics venv: the wire format, the controller and every error path against the
  TEST DOUBLE ``tests/fabrics_double.py`` (the real worker loop with a PD attractor that is not
  fabrics), the geometry of the collision points and obstacles, the campaign's skip and report;
- with it (skipped, with the reason, when ``python -m sim.bench.strategies.fabrics_setup`` has
  not made it): the real fabrics, its kinematics against :class:`elastic.geometry.arm.PlanarArm`.
"""

from __future__ import annotations

import dataclasses
import io
import json
import math
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from elastic.errors import InputError
from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Circle, Polygon, Scene
from sim.bench.campaign import Job, build_report, markdown, run_job, strip_wall
from sim.bench.campaign.jobs import LEGS, merge_diagnostics
from sim.bench.strategies import available
from sim.bench.strategies import fabrics_wire as wire
from sim.bench.strategies.fabrics_client import (
    ENV_VAR,
    FabricsWorker,
    FabricsWorkerError,
    unavailable,
)
from sim.bench.strategies.fabrics_peer import (
    PARKED,
    FabricsController,
    FabricsParams,
    collision_points,
    guaranteed_clearance,
    obstacle_rows,
)
from sim.episode import EpisodeConfig

DOUBLE = Path(__file__).with_name("fabrics_double.py")
SCRIPT_VAR = "FABRICS_DOUBLE_SCRIPT"  # tests/fabrics_double.py reads its script from it
ARM = PlanarArm((10.0, 7.0), link_radius=0.1)
START, GOAL = np.array([np.pi / 2, np.pi / 4]), np.array([2.0, 1.3])


def double(goal: Any = GOAL, n_obstacles: int = 2, **script: Any) -> FabricsController:
    """A controller on the TEST DOUBLE worker, scripted by ``script`` (see the double)."""
    params = FabricsParams(tick_timeout=float(script.pop("tick_timeout", 30.0)))
    os.environ[SCRIPT_VAR] = json.dumps(script)  # read by the double when it starts
    try:
        return FabricsController(
            ARM, goal, n_obstacles=n_obstacles, params=params, python=sys.executable, script=DOUBLE
        )
    finally:
        del os.environ[SCRIPT_VAR]


def run(ctrl: FabricsController, ticks: int, dt: float = 0.01) -> list[Any]:
    q, cmds = START.copy(), []
    for _ in range(ticks):
        cmd = ctrl.step(q, Scene([]), dt)
        cmds.append((q, cmd))
        q = cmd.q
    return cmds


# ---------------------------------------------------------------------- the wire format
def test_wire_round_trips_ticks_actions_and_frames() -> None:
    rng = np.random.default_rng(0)
    q, qdot, goal = rng.normal(size=(3, 2))
    obstacles = rng.normal(size=(3, wire.OBSTACLE_FIELDS))
    tick = wire.decode_tick(wire.encode_tick(q, qdot, goal, obstacles), 2, 3)
    for a, b in zip(tick, (q, qdot, goal, obstacles), strict=True):
        assert np.array_equal(a, b)
    assert len(wire.encode_tick(q, qdot, goal, np.zeros((8, 5)))) == 368  # the docstring's size
    action = wire.decode_action(wire.encode_action(np.array([1.5, -2.0]), 3.0, 1e-4), 2)
    assert action.qddot.tolist() == [1.5, -2.0] and (action.magnitude, action.seconds) == (
        3.0,
        1e-4,
    )
    data = wire.frame(wire.TICK, b"abc") + wire.frame(wire.QUIT)
    pos = 0

    def read_exactly(k: int) -> bytes:
        nonlocal pos
        pos += k
        return data[pos - k : pos]

    assert wire.read_frame(read_exactly) == (wire.TICK, b"abc")
    assert wire.read_frame(read_exactly) == (wire.QUIT, b"")


def test_wire_refuses_malformed_payloads() -> None:
    with pytest.raises(wire.WireError, match="expected 88"):
        wire.decode_tick(b"\0" * 64, 2, 1)
    with pytest.raises(wire.WireError, match="protocol"):
        wire.decode_setup(json.dumps({"protocol": 99}).encode())
    with pytest.raises(wire.WireError, match="out of range"):
        wire.read_frame(lambda k: b"\0" * k)  # a zero length prefix


# ---------------------------------------------------------------------- geometry
def test_collision_points_cover_every_link_at_most_spacing_apart() -> None:
    points = collision_points([10.0, 7.0], 2.0)
    assert points == [(0, 2.0), (0, 4.0), (0, 6.0), (0, 8.0), (0, 10.0),
                      (1, 1.75), (1, 3.5), (1, 5.25), (1, 7.0)]  # fmt: skip
    for spacing in (0.7, 1.0, 3.3, 20.0):
        for link, length in enumerate((10.0, 7.0)):
            s = np.array(
                [0.0] + [p for k, p in collision_points([10.0, 7.0], spacing) if k == link]
            )
            assert s[-1] == pytest.approx(length) and np.all(np.diff(s) <= spacing + 1e-12)


def test_guaranteed_clearance_bounds_the_capsule_when_every_sphere_clears() -> None:
    """Random discs that clear every sphere of a link's points clear its capsule by at least the
    bound (and discs near the worst case come close to it)."""
    rng = np.random.default_rng(1)
    length, h, rho, link_radius = 10.0, 2.0, 1.0, 0.1
    centres = np.array([[s, 0.0] for _, s in collision_points([length], h)])
    worst = math.inf
    for _ in range(20000):
        r = float(rng.uniform(0.3, 3.0))
        c = rng.uniform((-2.0, -5.0), (length + 2.0, 5.0))
        if np.min(np.linalg.norm(centres - c, axis=1)) < r + rho:
            continue
        t = np.clip(c[0], centres[0, 0], length)  # from the first point (the base: pedestal)
        capsule = math.hypot(c[0] - t, c[1]) - r - link_radius
        bound = guaranteed_clearance(h, rho, r, link_radius)
        assert capsule >= bound - 1e-9
        worst = min(worst, capsule - bound)
    assert worst < 0.05
    assert guaranteed_clearance(2.0, 1.0, 1.0, 0.1) == pytest.approx(math.sqrt(3) - 1.1)


def test_obstacle_rows_bound_polygons_and_park_the_missing() -> None:
    square = Polygon([(2.0, 2.0), (4.0, 2.0), (4.0, 3.0), (2.0, 3.0)], velocity=(0.5, -1.0))
    scene = Scene([Circle((-5.0, 6.0), 1.5, velocity=(1.0, 0.0)), square])
    rows = obstacle_rows(scene, 4)
    assert rows[0].tolist() == [-5.0, 6.0, 1.0, 0.0, 1.5]
    centre, r = rows[1, :2], rows[1, 4]
    assert np.all(np.linalg.norm(square.vertices - centre, axis=1) <= r + 1e-12)  # contains it
    assert rows[1, 2:4].tolist() == [0.5, -1.0]
    assert np.all(np.hypot(rows[2:, 0], rows[2:, 1]) > PARKED - 1)  # parked far beyond reach 17
    assert np.all(rows[2:, 2:4] == 0)
    with pytest.raises(InputError, match="built for 1 obstacles"):
        obstacle_rows(scene, 1)


# ---------------------------------------------------------------------- controller (double)
def test_double_controller_reaches_the_goal_within_the_speed_limit() -> None:
    with double() as ctrl:
        cmds = run(ctrl, 600)
        assert ctrl.done
        for q0, cmd in cmds:
            assert np.max(np.abs(cmd.q - q0)) <= ctrl.max_joint_speed * 0.01 + 1e-12
        reached = [e for _, c in cmds for e in c.events if e.kind == "goal_reached"]
        assert len(reached) == 1
        assert np.allclose(cmds[-1][1].q, GOAL, atol=1e-12)  # rests exactly at the goal
        assert ctrl.worker.alive
    assert not ctrl.worker.alive


def test_clamp_ticks_are_the_ticks_the_speed_limit_cut() -> None:
    """An independent replay of the double's law ``qddot = k (goal - q) - 2 sqrt(k) qdot``."""
    with double(gain=400.0) as ctrl:
        cmds = run(ctrl, 300)
        k, v, dt = 400.0, ctrl.max_joint_speed, 0.01
        qdot, clamped = np.zeros(2), 0
        for q0, cmd in cmds:
            if cmd.mode == "goal":
                break
            want = qdot + dt * (k * (GOAL - q0) - 2 * math.sqrt(k) * qdot)
            clamped += int(np.any(np.abs(want) > v))
            qdot = np.clip(want, -v, v)
            assert np.allclose(cmd.qdot, qdot)
        assert clamped > 10
        assert ctrl.stats["clamp_ticks"] == clamped


def test_zeroed_and_nonfinite_actions_are_counted_and_the_arm_coasts() -> None:
    with double(zero_at=[20, 21, 22], zero_magnitude=3e7, nan_at=[30]) as ctrl:
        cmds = run(ctrl, 40)
        s = ctrl.stats
        assert (s["zero_actions"], s["zeroed_large"], s["zeroed_small"], s["nonfinite"]) == (
            3,
            3,
            0,
            1,
        )
        assert s["max_action"] == 3e7
        for k in (20, 21, 22, 30):
            assert cmds[k][1].mode == "coast"
            assert np.array_equal(cmds[k][1].qdot, cmds[k - 1][1].qdot)
        assert cmds[19][1].mode == cmds[23][1].mode == "follow"
        d = ctrl.diagnostics()
        assert len(d["tick_ms_compute"]) == len(d["tick_ms_round_trip"]) == 40


def test_a_crashed_worker_is_a_clear_error_not_a_hang() -> None:
    ctrl = double(crash_at=2)
    run(ctrl, 2)
    with pytest.raises(FabricsWorkerError, match=r"exited.*exit status 3"):
        ctrl.step(START, Scene([]), 0.01)
    assert not ctrl.worker.alive
    with pytest.raises(FabricsWorkerError, match="closed"):
        ctrl.step(START, Scene([]), 0.01)


def test_a_silent_worker_times_out_and_is_killed() -> None:
    ctrl = double(hang_at=1, tick_timeout=0.5)
    run(ctrl, 1)
    with pytest.raises(FabricsWorkerError, match="no answer within the timeout"):
        ctrl.step(START, Scene([]), 0.01)
    assert not ctrl.worker.alive


def test_worker_errors_carry_their_traceback() -> None:
    with double(raise_at=0) as ctrl:
        with pytest.raises(
            FabricsWorkerError, match=r"(?s)reported an error.*told to fail at tick 0"
        ):
            ctrl.step(START, Scene([]), 0.01)
    with pytest.raises(FabricsWorkerError, match="fail its build"):
        double(fail_build=True)


def test_printing_while_building_does_not_corrupt_the_protocol() -> None:
    with double(print_at_build=True) as ctrl:
        assert len(run(ctrl, 3)) == 3


def test_the_worker_ends_when_its_controller_goes() -> None:
    """A worker whose input closes (its controller's process died) exits by itself."""
    setup = wire.setup_message([10.0, 7.0], [(0, 10.0), (1, 7.0)], 0, 1.0, 1.0)
    proc = subprocess.Popen(
        [sys.executable, "-I", str(DOUBLE)], stdin=subprocess.PIPE, stdout=subprocess.PIPE
    )
    assert proc.stdin is not None and proc.stdout is not None
    proc.stdin.write(wire.frame(wire.SETUP, wire.encode_json(setup)))
    proc.stdin.flush()
    assert wire.read_frame(proc.stdout.read)[0] == wire.READY
    proc.stdin.close()
    assert proc.wait(timeout=10) == 0
    proc.stdout.close()


def test_bad_arguments_are_input_errors() -> None:
    with pytest.raises(InputError):
        FabricsParams(goal_weight=0.0)
    with pytest.raises(InputError):
        FabricsController(ARM, GOAL, n_obstacles=-1, python=sys.executable, script=DOUBLE)
    with pytest.raises(FabricsWorkerError, match="cannot start"):
        FabricsController(ARM, GOAL, n_obstacles=1, python="/nonexistent/python", script=DOUBLE)


# ---------------------------------------------------------------------- venv and campaign
def test_without_its_venv_fabrics_is_unavailable_with_the_way_to_make_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv(ENV_VAR, str(tmp_path / "absent"))
    why = available("fabrics")
    assert why is not None and "fabrics_setup" in why and str(tmp_path / "absent") in why
    (tmp_path / "bare" / "bin").mkdir(parents=True)
    (tmp_path / "bare" / "bin" / "python").touch()
    assert "no fabrics package" in str(unavailable(tmp_path / "bare"))


def test_the_campaign_skips_fabrics_without_its_venv(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from sim.bench.__main__ import main

    monkeypatch.setenv(ENV_VAR, str(tmp_path / "absent"))
    argv = ["--strategies", "open-loop,fabrics", "--modes", "moving", "--counts", "2",
            "--speeds", "1", "--episodes", "1", "--duration", "1", "--no-plots",
            "--executor", "serial", "--out-dir", str(tmp_path)]  # fmt: skip
    with open(tmp_path / "out.txt", "w") as stream:
        assert main(argv, stream=stream) == 0
    doc = json.loads((tmp_path / "bench-campaign.json").read_text())
    assert doc["meta"]["strategies"] == ["open-loop"]
    assert "fabrics_setup" in doc["meta"]["skipped"]["fabrics"]
    assert "Skipped: fabrics (" in (tmp_path / "bench-campaign.md").read_text()
    assert "fabrics" not in doc


def test_the_campaign_reports_fabrics_pathologies_per_episode() -> None:
    """run_job with the TEST DOUBLE's controller: diagnostics merged over legs, compacted in the
    report's episodes, summed in its fabrics section and printed in its Markdown."""
    config = EpisodeConfig(mode="moving", n_obstacles=2, speed=1.0, seed=1000, duration=6.0, legs=2)
    made: list[FabricsController] = []

    def factory(arm: PlanarArm, goal: np.ndarray, cfg: EpisodeConfig) -> FabricsController:
        assert not any(c.worker.alive for c in made)  # the last leg's worker has ended
        made.append(double(goal, cfg.n_obstacles, zero_at=[5, 6], zero_magnitude=2e6))
        return made[-1]

    record = run_job(Job(0, "fabrics", config), factory=factory)
    assert len(made) == LEGS and not any(c.worker.alive for c in made)  # run_job closed them
    d = record["diagnostics"]
    assert d["zeroed_large"] == 2 * LEGS and d["ticks"] == record["ticks"]
    assert len(d["tick_ms_compute"]) == record["ticks"]
    report = build_report(
        [record], ["fabrics"], {"strategies": ["fabrics"], "latency": "none"}, 1.0
    )
    episode = report["episodes"][0]["diagnostics"]
    assert not any(isinstance(v, list) and not k.startswith("wall") for k, v in episode.items())
    assert episode["tick_ms_round_trip_p50"] >= episode["tick_ms_compute_p50"]
    assert report["fabrics"]["zeroed_large"] == 2 * LEGS
    assert report["fabrics"]["free_episodes_zeroed_large"] == (1 if not record["contacts"] else 0)
    report["meta"] = {**report["meta"], "modes": ["moving"], "counts": [2], "speeds": [1.0],
                      "episodes": 1, "seed": 1000, "duration": 6.0, "rate": 100.0,
                      "workers": 1, "executor": "serial", "control_intervals": {},
                      "infeasible": {}, "skipped": {}}  # fmt: skip
    assert "## fabrics: pathologies and cost" in markdown(report)


def test_merge_diagnostics_sums_counts_maximises_maxima_and_joins_lists() -> None:
    a = {"ticks": 3, "max_action": 5.0, "tick_ms_compute": [1.0]}
    b = {"ticks": 4, "max_action": 2.0, "tick_ms_compute": [2.0, 3.0]}
    assert merge_diagnostics([a, b]) == {
        "ticks": 7,
        "max_action": 5.0,
        "tick_ms_compute": [1.0, 2.0, 3.0],
    }
    assert a["tick_ms_compute"] == [1.0]  # inputs untouched


# ---------------------------------------------------------------------- the real fabrics
needs_venv = pytest.mark.skipif(
    unavailable() is not None, reason=f"fabrics venv absent: {unavailable()}"
)


@needs_venv
def test_fabrics_collision_points_are_the_arms() -> None:
    """The casadi expressions fabrics plans with, against PlanarArm's joint positions."""
    points = collision_points([10.0, 7.0], 2.0)
    setup = wire.setup_message([10.0, 7.0], points, 1, 1.0, 1.0)
    rng = np.random.default_rng(2)
    with FabricsWorker(setup) as worker:
        for q in rng.uniform(-4, 4, (20, 2)):
            joints = ARM.fk(q)  # (3, 2): base, elbow, tip
            want = [joints[k] + s / ARM.lengths[k] * (joints[k + 1] - joints[k]) for k, s in points]
            assert np.allclose(worker.points(q), want, atol=1e-9)


@needs_venv
def test_fabrics_goes_round_a_disc_on_the_straight_line_to_the_goal() -> None:
    disc = Scene([Circle((-8.86, 12.77), 1.0)])
    line = START + np.linspace(0.0, 1.0, 101)[:, None] * (GOAL - START)
    assert disc.clearance(ARM, line).min() < -0.4  # the straight line in joint space collides
    with FabricsController(ARM, GOAL, n_obstacles=1) as c:
        q = START.copy()
        for _ in range(3000):
            cmd = c.step(q, disc, 0.01)
            assert np.max(np.abs(cmd.q - q)) <= 0.01 + 1e-12
            q = cmd.q
            assert float(disc.clearance(ARM, q)) > 0.5
            if c.done:
                break
        assert c.done and np.array_equal(q, GOAL)
        assert c.stats["zero_actions"] == c.stats["nonfinite"] == 0


@needs_venv
def test_fabrics_zeroes_a_huge_action_and_the_controller_counts_it() -> None:
    """A disc 0.01 outside a point's sphere, closing at 3 units/s: fabrics' action exceeds 1e6
    and compute_action returns exactly zero; the arm coasts (here: at rest, so it stays)."""
    q = np.array([np.pi / 2, np.pi / 4])  # link 1 along +y: a point at (0, 6)
    scene = Scene([Circle((2.01, 6.0), 1.0, velocity=(-3.0, 0.0))])
    params = FabricsParams(body_margin=1.0)
    with FabricsController(ARM, q + 0.5, n_obstacles=1, link_radius=0.0, params=params) as c:
        cmd = c.step(q, scene, 0.01)
        assert cmd.mode == "coast" and np.array_equal(cmd.q, q)
        assert c.stats["zeroed_large"] == c.stats["zero_actions"] == 1
        assert c.stats["max_action"] > 1e6


@needs_venv
def test_fabrics_episodes_are_a_function_of_their_seed() -> None:
    """Two runs of one campaign episode agree on everything but the wall-clock keys."""
    config = EpisodeConfig(mode="crossing", n_obstacles=2, speed=2.0, seed=1000, duration=2.0)
    a, b = (run_job(Job(0, "fabrics", config)) for _ in range(2))
    assert a["ticks"] == 200 and a["diagnostics"]["ticks"] == 200
    assert strip_wall(a) == strip_wall(b)


def test_the_tuning_sweep_keeps_the_best_of_each_stage_and_reuses_known_results(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A fake evaluation (not fabrics) whose successes peak at goal weight 4 and margin 1.4;
    ties on successes go to fewer contact episodes."""
    from sim.bench.strategies import fabrics_tune

    runs: list[str] = []

    def fake(params: FabricsParams, configs: Any, pool: Any) -> dict[str, Any]:
        runs.append(fabrics_tune.label(params))
        ok = 100 - 10 * abs(params.goal_weight - 4.0) - 10 * abs(params.body_margin - 1.4)
        contacts = 0 if params.planner == fabrics_tune.STRONG else 1
        return {"setting": fabrics_tune.label(params), "params": dataclasses.asdict(params),
                "episodes": 10, "successes": round(ok), "contact_episodes": contacts,
                "timeouts": 0, "median_time_to_goal": 1.0, "zeroed_large_episodes": 0,
                "clamp_ticks": 0, "tick_ms_compute_p50": 0.1}  # fmt: skip

    monkeypatch.setattr(fabrics_tune, "evaluate", fake)
    out = fabrics_tune.sweep([], 1, out=io.StringIO())
    chosen = FabricsParams(goal_weight=4.0, body_margin=1.4, planner=fabrics_tune.STRONG)
    assert out["chosen"] == fabrics_tune.label(chosen)
    assert len(runs) == len(set(runs)) == sum(len(v) for _, v in fabrics_tune.STAGES) - 2
    again = fabrics_tune.sweep([], 1, out=io.StringIO(), known=out["results"])
    assert again["chosen"] == out["chosen"] and len(runs) == len(set(runs))  # nothing rerun


def test_factory_builds_with_the_episode_arms_radius(monkeypatch: pytest.MonkeyPatch) -> None:
    """The factory takes the link radius from the arm (an EpisodeConfig's ``link_radius`` is None
    for "the arm's own"): it raised TypeError on float(None) before."""
    from sim.bench.strategies import fabrics_peer

    seen: dict[str, Any] = {}

    def recording_controller(arm: PlanarArm, goal: Any, **kwargs: Any) -> dict[str, Any]:
        seen.update(kwargs)  # a TEST DOUBLE of FabricsController: records its arguments
        return seen

    monkeypatch.setattr(fabrics_peer, "FabricsController", recording_controller)
    arm = PlanarArm((10.0, 7.0), link_radius=0.25)
    fabrics_peer.fabrics_factory()(arm, GOAL, EpisodeConfig(n_obstacles=3))
    assert seen["link_radius"] == 0.25 and seen["n_obstacles"] == 3
