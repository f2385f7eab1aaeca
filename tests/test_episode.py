"""Tests of sim.episode: the shared episode loop, its config validation and its metrics."""

from __future__ import annotations

import dataclasses
import json
import math
import os
import signal
from types import SimpleNamespace
from typing import ClassVar

import numpy as np
import pytest

from bezier.paper import GOAL, PARK
from elastic.errors import InputError, UnknownOptionError
from elastic.geometry.angles import wrap_angle
from sim.controller import EpisodeEvent
from sim.episode import EpisodeConfig, make_arm, make_world, run_episode
from sim.results import EpisodeResult, Progress
from tests.oracle import clearance_dense

JSON_KEYS = {
    "contacts",
    "goals_reached",
    "strip_breaks",
    "fallbacks",
    "min_clearance",
    "ticks",
    "tick_ms_p50",
    "tick_ms_p99",
    "sim_seconds",
    "wall_seconds",
}


class Blind:
    """Moves straight to the goal at the speed limit, ignoring obstacles (a test double of a
    :class:`sim.controller.Controller`): no strip, counters that stay 0, no clearance."""

    def __init__(self, arm, goal, config, interrupt_at=None):
        self.goal = np.asarray(goal, dtype=float)
        self.limit = config.max_joint_speed
        self.done = False
        self.strip = None
        self.breaks = self.fallbacks = self.fallback_failures = self.evasions = self.holds = 0
        self.ticks = 0
        self.interrupt_at = interrupt_at

    def step(self, q_now, scene, dt):
        self.ticks += 1
        if self.interrupt_at is not None and self.ticks > self.interrupt_at:
            raise KeyboardInterrupt
        err = wrap_angle(self.goal - q_now)
        events = []
        if np.max(np.abs(err)) < 1e-9:
            if not self.done:
                events.append(EpisodeEvent("goal_reached", "at goal"))
            self.done = True
        q = q_now + np.clip(err, -self.limit * dt, self.limit * dt)
        return SimpleNamespace(q=q, qdot=(q - q_now) / dt, events=events, clearance=math.nan)


class Spy:
    """Wraps a controller and keeps every (q_now, scene) it was given."""

    seen: ClassVar[list] = []

    def __init__(self, inner):
        self.inner = inner

    def step(self, q_now, scene, dt):
        Spy.seen.append((np.array(q_now), scene))
        return self.inner.step(q_now, scene, dt)

    def __getattr__(self, name):
        return getattr(self.inner, name)


def _non_wall(r: EpisodeResult) -> dict:
    d = {f.name: getattr(r, f.name) for f in dataclasses.fields(r)}
    for name in EpisodeResult.WALL_FIELDS:
        d.pop(name)
    d["contact_events"] = [(c.time, c.link, c.obstacle, c.point.tolist(), c.depth)
                           for c in r.contact_events]  # fmt: skip
    return d


def test_same_config_same_result_except_wall_clock():
    cfg = EpisodeConfig(mode="moving", n_obstacles=5, speed=2.0, seed=3, duration=2.5)
    a, b = run_episode(cfg), run_episode(cfg)
    assert a.ticks == 250 and math.isclose(a.sim_seconds, 2.5)
    assert _non_wall(a) == _non_wall(b)
    ja, jb = a.to_json(), b.to_json()
    for key in [k for k in ja if k.startswith(("wall", "tick_ms")) or k == "realtime_factor"]:
        ja.pop(key), jb.pop(key)
    assert ja == jb
    assert len(a.tick_ms) == a.ticks and np.all(a.tick_ms >= 0)


def test_static_run_reaches_goals_and_metrics_agree_with_independent_checks():
    """Clearance against a dense oracle over every tick, path length >= straight-line bound."""
    from sim.episode import elastic_controller

    Spy.seen = []
    cfg = EpisodeConfig(mode="static", n_obstacles=3, seed=0, duration=3.0)
    r = run_episode(cfg, controller_factory=lambda arm, g, c: Spy(elastic_controller(arm, g, c)))
    assert r.contacts == 0 and r.contact_events == []
    assert r.goals_reached >= 2 and r.legs >= r.goals_reached
    assert len(r.time_to_goal) == r.goals_reached and all(t > 0 for t in r.time_to_goal)
    # Each completed leg moves at least the straight joint distance, at most max speed * time.
    leg = float(np.linalg.norm(wrap_angle(np.subtract(GOAL, PARK))))
    assert r.path_length >= r.goals_reached * leg - 1e-9
    assert r.path_length <= cfg.max_joint_speed * math.sqrt(2) * r.sim_seconds + 1e-9
    # The first leg cannot be faster than the slowest joint's straight distance at full speed.
    assert r.time_to_goal[0] >= np.max(np.abs(wrap_angle(np.subtract(GOAL, PARK)))) - 1e-9
    arm = make_arm(cfg)
    qs = np.array([q for q, _ in Spy.seen])
    dense = clearance_dense(arm, Spy.seen[0][1], qs, point_step=0.01).min()
    assert r.min_clearance > 0 and abs(r.min_clearance - dense) < 0.02


def test_legs_stop_the_run_after_the_last_goal_and_dwell():
    cfg = EpisodeConfig(mode="static", n_obstacles=2, seed=2, duration=10.0, legs=1, dwell=0.2)
    r = run_episode(cfg)
    assert r.legs == 1 and r.goals_reached == 1
    assert r.ticks < cfg.n_ticks
    # arrival tick + dwell ticks (the arrival tick counts as the first resting tick)
    assert r.ticks == round((r.time_to_goal[0] + cfg.dwell) * cfg.rate)


def test_custom_controller_with_zero_counters_and_no_clearance():
    seen = []
    cfg = EpisodeConfig(mode="static", n_obstacles=0, duration=3.0, dwell=0.0, strategy="blind")
    r = run_episode(cfg, controller_factory=Blind, progress=seen.append)
    assert r.strip_breaks == r.fallbacks == r.fallback_failures == r.evasions == r.holds == 0
    assert r.min_clearance == math.inf and r.to_json()["min_clearance"] is None
    # PARK -> GOAL: the largest joint change is pi/4 at 1 rad/s: 0.785 s, i.e. 79 ticks.
    assert r.time_to_goal[0] == pytest.approx(0.79, abs=1e-9)
    assert r.goals_reached == 3 and r.to_json()["strategy"] == "blind"
    assert all(isinstance(p, Progress) for p in seen)
    ticks = [p.tick for p in seen]
    assert ticks == sorted(ticks) and ticks[-1] == r.ticks and seen[-1].fraction == 1.0


def test_json_has_the_keys_and_is_serialisable():
    r = run_episode(EpisodeConfig(duration=0.5))
    j = r.to_json()
    assert JSON_KEYS <= set(j)
    assert j["ticks"] == 50 and j["config"]["mode"] == "moving"
    json.dumps(j, allow_nan=False)


def test_ctrl_c_ends_the_loop_with_a_partial_result():
    cfg = EpisodeConfig(mode="static", n_obstacles=2, duration=5.0)
    r = run_episode(cfg, controller_factory=lambda a, g, c: Blind(a, g, c, interrupt_at=40))
    assert r.interrupted and r.ticks == 40 and math.isclose(r.sim_seconds, 0.4)


class SignallingRecorder:
    """A recorder test double: sends this process a real SIGINT while logging tick ``at``, the
    worst moment (the world has stepped, the tick is counted, its record not yet written)."""

    def __init__(self, at: int) -> None:
        self.world = None
        self.at = at
        self.ticks: list[int] = []

    def attach(self, world) -> None:
        self.world = world

    def log_tick(self, tick, t, q, **kwargs) -> None:
        if tick == self.at:
            os.kill(os.getpid(), signal.SIGINT)
        self.ticks.append(tick)

    def log_event(self, note) -> None:
        pass

    def flush(self) -> None:
        pass


def test_a_sigint_while_a_tick_is_recorded_ends_the_loop_after_that_tick():
    """Ctrl-C is acted on between ticks: every counted tick is recorded, none cut in half."""
    cfg = EpisodeConfig(mode="static", n_obstacles=2, duration=5.0)
    rec = SignallingRecorder(at=30)
    r = run_episode(cfg, controller_factory=Blind, recorder=rec)  # type: ignore[arg-type]
    assert r.interrupted
    assert rec.ticks == list(range(r.ticks)) and r.ticks == 31


def test_the_world_is_the_configured_one():
    cfg = EpisodeConfig(mode="mixed", n_obstacles=4, speed=1.0, seed=5, rate=50.0)
    w = make_world(cfg)
    assert w.dt == pytest.approx(0.02) and w.n_obstacles == 4
    assert sorted(w.nominal_speeds.tolist()) == [0.0, 0.0, 1.0, 1.0]
    assert np.allclose(w.q, PARK)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"mode": "sideways"},
        {"n_obstacles": -1},
        {"n_obstacles": 2.5},
        {"speed": -1.0},
        {"speed": math.nan},
        {"mode": "crossing", "speed": 0.0},
        {"polygons": 1.5},
        {"seed": -3},
        {"duration": 0.0},
        {"rate": 0.0},
        {"rate": -10.0},
        {"duration": 0.001, "rate": 100.0},
        {"max_joint_speed": 0.0},
        {"link_radius": -0.1},
        {"resolution_deg": 180.0},
        {"legs": -1},
        {"legs": True},
        {"dwell": -0.5},
        {"strategy": ""},
    ],
)
def test_bad_config_raises_input_error(kwargs):
    with pytest.raises(InputError):
        EpisodeConfig(**kwargs)


def test_unknown_strategy_and_bad_config_type():
    with pytest.raises(UnknownOptionError, match="elastic"):
        run_episode(EpisodeConfig(strategy="nope", duration=0.1))
    with pytest.raises(InputError):
        run_episode({"mode": "moving"})  # type: ignore[arg-type]
