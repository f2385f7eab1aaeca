"""Latency in simulated time (sim.latency and the episode loop): a controller's computation is
charged in ticks, the world moves meanwhile and the arm holds still."""

from __future__ import annotations

import math
import time
from types import SimpleNamespace

import numpy as np
import pytest

from bezier.paper import PARK
from elastic.errors import InputError
from sim.episode import EpisodeConfig, make_world, run_episode
from sim.latency import check_latency, parse_latency, ticks_charged


def centres(scene) -> np.ndarray:
    """``(M, 2)`` the obstacles' centres in a scene (discs only)."""
    return np.array([o.center for o in scene.obstacles])


class FakeClock:
    """A wall clock (s) that moves only when a test double moves it."""

    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


class Still:
    """Holds the arm still every step and keeps the obstacle centres of every scene it is given
    (a test double of a Controller); ``sleep`` s of wall time per step: real sleep, or with
    ``clock`` (a :class:`FakeClock`) that clock moved on by ``sleep``."""

    def __init__(self, arm, goal, config, sleep: float = 0.0, clock: FakeClock | None = None):
        self.sleep, self.clock = sleep, clock
        self.seen: list[np.ndarray] = []
        self.done = False
        self.strip = None
        self.breaks = self.fallbacks = self.fallback_failures = self.evasions = self.holds = 0

    def step(self, q_now, scene, dt):
        if self.clock is not None:
            self.clock.now += self.sleep
        elif self.sleep:
            time.sleep(self.sleep)
        self.seen.append(centres(scene))
        return SimpleNamespace(q=q_now.copy(), qdot=0 * q_now, events=(), clearance=math.nan)


class Turning(Still):
    """Turns joint 0 at ``rate`` rad/s: each command is ``q_now + (rate dt, 0)``."""

    rate = 0.5

    def step(self, q_now, scene, dt):
        super().step(q_now, scene, dt)
        q = q_now + np.array([self.rate * dt, 0.0])
        return SimpleNamespace(q=q, qdot=(q - q_now) / dt, events=(), clearance=math.nan)


class Tape:
    """A recorder test double: the arm's configuration at the end of every tick."""

    def __init__(self) -> None:
        self.world = None
        self.q: list[np.ndarray] = []

    def attach(self, world) -> None:
        self.world = world

    def log_tick(self, tick, t, q, **kwargs) -> None:
        assert tick == len(self.q)
        self.q.append(np.array(q))

    def log_event(self, note) -> None:
        pass

    def flush(self) -> None:
        pass


def held_world_snapshots(config: EpisodeConfig, ticks: int) -> list[np.ndarray]:
    """The obstacle centres at ticks 0..ticks of the episode's world with the arm held at PARK
    (an independent run of the same deterministic world)."""
    world = make_world(config)
    out = [centres(world.snapshot())]
    for _ in range(ticks):
        world.step(np.array(PARK), np.zeros(2))
        out.append(centres(world.snapshot()))
    return out


def run_with(factory, clock=time.perf_counter, **config) -> tuple[list, object]:
    made = []

    def build(arm, goal, cfg):
        made.append(factory(arm, goal, cfg))
        return made[-1]

    cfg = EpisodeConfig(mode="moving", n_obstacles=3, speed=2.0, seed=1, polygons=0.0, **config)
    return made, run_episode(cfg, controller_factory=build, clock=clock)


def test_a_step_charged_50_ms_sees_the_world_5_ticks_later_at_100_hz():
    (ctrl,), r = run_with(Still, duration=1.0, latency=0.05)
    truth = held_world_snapshots(r.config, r.ticks)
    assert r.ticks == 100 and len(ctrl.seen) == 20 and r.latency_ticks == 80
    for i, seen in enumerate(ctrl.seen):
        assert np.array_equal(seen, truth[5 * i])  # the snapshot of tick 5 i, bit for bit
    assert not np.array_equal(truth[5], truth[1])  # the obstacles did move in between


def test_a_controller_that_sleeps_50_ms_sees_the_world_as_many_ticks_later_as_it_took():
    """Under measured latency a step that takes 50 ms of wall time is charged ceil(wall / dt) = 5
    ticks, the count read from the step's own measured time. The wall clock is a fake that each
    step moves on by 50 ms (a real sleep lasts longer, by an amount the machine's load decides,
    and a long enough one leaves the 0.5 s episode a single step)."""
    clock = FakeClock()
    (ctrl,), r = run_with(lambda a, g, c: Still(a, g, c, sleep=0.05, clock=clock), clock,
                          duration=0.5, latency="measured")  # fmt: skip
    truth = held_world_snapshots(r.config, r.ticks)
    ticks = [ticks_charged(ms / 1e3, r.config.dt) for ms in r.tick_ms]
    assert len(ticks) == len(ctrl.seen) >= 2 and min(ticks) >= 5
    assert ticks == [5] * 10 and r.ticks == 50  # steps at ticks 0, 5, ..., 45
    k = 0
    for i, seen in enumerate(ctrl.seen):
        assert np.array_equal(seen, truth[k]), i  # the snapshot of the tick its turn came at
        k += ticks[i]
    assert r.latency_ticks >= 4 * (len(ctrl.seen) - 1) and r.latency_ticks == 4 * 10
    assert r.wall_seconds == pytest.approx(0.5)  # the episode's wall time is on the same clock


def test_the_arm_holds_while_its_command_is_computed_then_executes_it():
    """Charged 3 ticks at 100 Hz: the arm stays put for 2 ticks, then moves one tick's step;
    each command starts from the configuration it was computed from."""
    tape = Tape()
    cfg = EpisodeConfig(mode="static", n_obstacles=0, duration=0.3, latency=0.03)
    r = run_episode(cfg, controller_factory=Turning, recorder=tape)  # type: ignore[arg-type]
    step = Turning.rate * cfg.dt
    expected = [PARK[0] + step * (1 + k // 3) if k % 3 == 2 else PARK[0] + step * (k // 3)
                for k in range(30)]  # fmt: skip
    assert np.allclose([q[0] for q in tape.q], expected, atol=1e-12)
    assert r.ticks == 30 and len(r.tick_ms) == 10 and r.latency_ticks == 20


def test_a_computation_that_fits_in_one_tick_costs_nothing():
    """latency 0 and 9 ms at 100 Hz give exactly the run of latency "none"."""
    runs = [run_with(Turning, duration=0.5, latency=lat)[1] for lat in ("none", 0.0, 0.009)]
    for r in runs:
        assert r.ticks == 50 and len(r.tick_ms) == 50 and r.latency_ticks == 0
        assert r.path_length == runs[0].path_length and r.min_clearance == runs[0].min_clearance


def test_an_episode_ends_on_time_even_inside_a_long_computation():
    (ctrl,), r = run_with(Still, duration=0.25, latency=0.1)
    assert r.ticks == 25 and len(ctrl.seen) == 3 and r.latency_ticks == 25 - 2


def test_ticks_charged_rounds_up_and_the_first_tick_is_free():
    assert ticks_charged(0.0, 0.01) == 1
    assert ticks_charged(0.0099, 0.01) == 1
    assert ticks_charged(0.01, 0.01) == 1
    assert ticks_charged(0.05, 0.01) == 5  # not 6 from 0.05 / 0.01 = 5.000000000000001
    assert ticks_charged(0.0501, 0.01) == 6
    assert ticks_charged(0.05, 0.02) == 3


@pytest.mark.parametrize("bad", ["fast", "", -0.01, math.nan, math.inf, True, None, [0.1]])
def test_bad_latency_is_refused(bad):
    with pytest.raises(InputError, match="latency"):
        check_latency(bad)
    with pytest.raises(InputError, match="latency"):
        EpisodeConfig(latency=bad)


def test_parse_latency_reads_the_command_line_forms():
    assert parse_latency("measured") == "measured" and parse_latency("none") == "none"
    assert parse_latency("0.02") == 0.02 and parse_latency("0") == 0.0
    for bad in ("-1", "nan", "inf", "soon"):
        with pytest.raises(InputError):
            parse_latency(bad)


def test_the_result_says_which_latency_ran():
    _, r = run_with(Still, duration=0.1, latency=0.02)
    j = r.to_json()
    assert j["latency"] == 0.02 and j["config"]["latency"] == 0.02 and j["latency_ticks"] == 5
