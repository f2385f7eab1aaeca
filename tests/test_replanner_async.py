"""The replanner with its plans made beside the loop (``fallback_mode`` "process" or "thread"):
a tick never waits for a plan, the arm holds or evades with certified motions meanwhile, a plan is
used only once re-certified from where the arm then is, a stale one is asked for again, and
nothing keeps running after ``close()``, an exception or Ctrl-C.

The tests assert the structure (the order of events, which tick a plan is used in relative to
the plan's own measured duration, certificates, live threads and processes), never wall-clock
durations.
"""

from __future__ import annotations

import os
import signal
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from elastic.control.replanner import Replanner
from elastic.errors import InputError
from elastic.geometry.scene import Circle, Scene
from elastic.params import ASYNC_FALLBACK_MODES
from sim.episode import EpisodeConfig, elastic_controller, run_episode
from tests.moving_world import Disc, MovingWorld
from tests.oracle import min_clearance_dense
from tests.test_planning import PATIENCE, plan_workers, wait_for
from tests.test_replanner import (
    ARM,
    GOAL,
    PARK,
    RecordingPlanner,
    StraightPlanner,
    check_events,
    global_planner,
    run,
)

FAR = Scene([Circle((-14.0, -14.0), 1.0)])  # nowhere near the arm
MID = ARM.fk(0.5 * (PARK + GOAL))[1:].mean(axis=0)  # the forearm's middle halfway to the goal


class Sleepy:
    """A planner test double: creates the file ``started`` (if given), waits until the test
    creates the file ``go`` (if given), sleeps ``seconds`` of wall time, then plans with
    ``inner``, then creates the file ``done`` (files: visible from a worker process too)."""

    def __init__(self, inner, seconds: float, done: Path | None = None, go: Path | None = None,
                 started: Path | None = None) -> None:  # fmt: skip
        self.inner, self.seconds, self.done, self.go = inner, seconds, done, go
        self.started = started

    def plan(self, start, goal, scene):
        if self.started is not None:
            self.started.touch()
        if self.go is not None:
            wait_for(self.go)
        time.sleep(self.seconds)
        traj = self.inner.plan(start, goal, scene)
        if self.done is not None:
            self.done.touch()
        return traj


class CatchingUp:
    """Lets the replanner's background plan catch up with simulated time before every tick (as
    ``sim.episode`` does under measured latency), then steps it."""

    def __init__(self, rp: Replanner) -> None:
        self.rp = rp

    def step(self, q, scene, dt):
        self.rp.catch_up()
        return self.rp.step(q, scene, dt)

    def __getattr__(self, name):
        return getattr(self.rp, name)


def asynchronous(planner, fallback, worker: str, **kw) -> Replanner:
    """The myopic controller (``lookahead=None``) unless told otherwise: these tests pin what
    the arm does while a plan is made (hold or evade); with the lookahead it would follow the
    space-time search's answer (tests/test_lookahead.py serves that search beside the loop)."""
    kw.setdefault("lookahead", None)
    return Replanner(ARM, GOAL, planner, fallback, fallback_mode=worker, **kw)


@pytest.mark.parametrize("worker", ASYNC_FALLBACK_MODES)
def test_a_planner_that_sleeps_200_ms_never_holds_up_a_tick(worker, tmp_path):
    """The first tick returns while the plan is still being made; until the plan is usable the
    arm holds with certified motions; the plan is used no earlier than its own duration after
    the request in the replanner's simulated time (here the loop is slower than real time: the
    plan is done long before), re-certified from where the arm is then. The plan starts when
    the test creates ``go``, after the first tick (a tick that waited for the plan would not
    return: the test would hang until the double's guard fails the plan)."""
    done, go = tmp_path / "done", tmp_path / "go"
    dt, nudged = 0.01, PARK + np.array([0.02, -0.01])  # the arm is pushed off the plan's start
    with asynchronous(Sleepy(StraightPlanner(ARM), 0.2, done, go), None, worker) as rp:
        cmd = rp.step(PARK, FAR, dt)
        assert not done.exists(), "step waited for the plan"
        assert rp.planning and rp.strip is None and cmd.status is None
        assert [e.reason for e in cmd.events if e.kind == "hold"] == ["waiting for a plan"]
        go.touch()
        wait_for(done)  # the loop waits for the planner on the wall clock
        q_now, held, end = PARK, 0, time.monotonic() + PATIENCE
        while not any(e.kind == "plan" for e in cmd.events):  # until the outcome has arrived
            assert cmd.mode == "hold" and cmd.certified and np.array_equal(cmd.q, q_now)
            assert rp.strip is None and rp.planning
            held += 1
            assert time.monotonic() < end, "the plan never arrived"  # a hang guard only
            q_now = nudged
            cmd = rp.step(q_now, FAR, dt)
        (plan,) = [e for e in cmd.events if e.kind == "plan"]
        used_at = rp.time - dt  # the snapshot time of the tick that used it
        assert plan.seconds >= 0.2 and used_at >= plan.seconds - 1e-9 and held >= 20
        strip = rp.strip
        assert strip is not None and strip.status.ok and not rp.planning
        assert np.array_equal(strip.configs[0], nudged)  # attached where the arm now is
        assert min_clearance_dense(ARM, FAR, strip.configs) > 0.0  # independent check
        assert cmd.mode == "follow"


@pytest.mark.parametrize("worker", ASYNC_FALLBACK_MODES)
def test_catching_up_lets_a_slow_plan_arrive_in_a_loop_faster_than_real_time(worker):
    """With catch_up between ticks (what sim.episode does under measured latency) a loop that
    would run far ahead of real time still gets the 200 ms plan, held meanwhile."""
    dt = 0.01
    with asynchronous(Sleepy(StraightPlanner(ARM), 0.2), None, worker) as rp:
        cmd, held = rp.step(PARK, FAR, dt), 0
        while not any(e.kind == "plan" for e in cmd.events):
            assert cmd.mode == "hold" and cmd.certified and rp.planning
            held += 1
            assert held < 10_000, "the plan never arrived"
            rp.catch_up()
            cmd = rp.step(PARK, FAR, dt)
        (plan,) = [e for e in cmd.events if e.kind == "plan"]
        assert rp.time - dt >= plan.seconds - 1e-9 and cmd.mode == "follow"


@pytest.mark.parametrize("worker", ASYNC_FALLBACK_MODES)
def test_a_stale_plan_is_discarded_and_asked_for_again(worker):
    """The first plan is made while the disc is far away; by the time it is usable the disc has
    moved onto its middle. It is discarded (plan_stale, never followed), planned again from the
    new scene (the straight planner now fails, the fallback goes around) and only that plan is
    followed, certified against the scene with the disc on the line."""
    blocked = Scene([Circle(MID, 1.5)])
    dt = 0.02
    with asynchronous(Sleepy(StraightPlanner(ARM), 0.05), global_planner(), worker) as rp:
        rp.step(PARK, Scene([Circle((-14.0, -14.0), 1.5)]), dt)
        kinds: list[str] = []
        for _ in range(5000):
            rp.catch_up()
            cmd = rp.step(PARK, blocked, dt)
            kinds += [e.kind for e in cmd.events]
            if "fallback_planned" in kinds:
                break
            assert cmd.mode == "hold" and cmd.certified and rp.strip is None
        assert "plan" not in kinds and rp.stale_plans == 1
        assert kinds.index("plan_stale") < kinds.index("fallback_planned")
        assert rp.plans == 1 and rp.fallbacks == 1
        assert rp.strip.status.ok and np.array_equal(rp.strip.configs[0], PARK)
        assert min_clearance_dense(ARM, blocked, rp.strip.configs) > 0.0


@pytest.mark.parametrize("worker", ASYNC_FALLBACK_MODES)
def test_moving_world_episodes_are_safe_with_plans_made_beside_the_loop(worker) -> None:
    """The safety property of the synchronous loop holds whatever the plans' timing: every
    executed motion passes the dense oracle and is certified."""
    dt, ticks = 0.04, 250
    for seed in range(4):
        world = MovingWorld.random(seed, 3 + seed % 2, speed=(1.0, 2.0), arm=ARM,
                                   keep_clear=[PARK, GOAL])  # fmt: skip
        with asynchronous(StraightPlanner(ARM), global_planner(), worker) as rp:
            out = run(CatchingUp(rp), world, PARK, ticks, dt)  # type: ignore[arg-type]
        assert out["worst"] > 0.0, f"episode {seed}: contact (oracle clearance {out['worst']})"
        assert all(c.certified for c in out["commands"]), f"episode {seed}: uncertified hold"
        check_events(out["events"], dt)


@pytest.mark.parametrize("worker", ASYNC_FALLBACK_MODES)
def test_an_occupied_goal_is_waited_for_then_reached_with_plans_beside_the_loop(worker) -> None:
    """As the synchronous test: a disc parks on the goal for 1.5 s; said once, then reached.
    Here the disc leaves within one tick (15 units in 20 ms): the plans' wall-clock latency (the
    machine's load) decides when the retries are asked for, and leaving at the synchronous
    test's 2 units/s, a retry asked for where the goal is clear but not yet reachable on the
    grid (a real fallback failure) came with some latencies (0.04 s, 0.06 s of 0-0.6 s)."""
    dt, retry = 0.04, 0.4
    tip = ARM.end_effector(GOAL)
    out_dir = tip / np.linalg.norm(tip)
    world = MovingWorld([Disc(tip, 1.0, 750.0 * out_dir, release=1.49, stop=1.51)], half=40.0)
    fallback = RecordingPlanner(global_planner())
    with asynchronous(StraightPlanner(ARM), fallback, worker, retry_interval=retry) as rp:
        out = run(CatchingUp(rp), world, PARK, 200, dt)  # type: ignore[arg-type]
    kinds = [e.kind for e in out["events"]]
    assert kinds.count("goal_occupied") == 1 and "fallback_failed" not in kinds
    assert "goal_reached" in kinds[kinds.index("fallback_planned") :]
    assert out["worst"] > 0.0 and rp.goal_waits == 1


@pytest.mark.parametrize("worker", ASYNC_FALLBACK_MODES)
def test_a_fallback_that_failed_on_the_occupied_goal_is_a_wait_though_it_cleared_since(
    worker, tmp_path
) -> None:
    """The fallback is asked for while a disc covers the goal, and fails there (the goal is in
    collision); by the tick its outcome is used the disc is gone. That is a wait for the occupied
    goal, not a fallback failure: judged on the scene the plan failed on, whatever its latency
    (the fallback runs from its ``started`` marker until the test creates ``go``)."""
    covered = Scene([Circle(ARM.end_effector(GOAL), 1.0)])
    started, go, dt = tmp_path / "started", tmp_path / "go", 0.04
    fallback = Sleepy(global_planner(), 0.0, go=go, started=started)
    kinds: list[str] = []
    end = time.monotonic() + PATIENCE  # a hang guard only
    with asynchronous(StraightPlanner(ARM), fallback, worker) as rp:
        while not started.exists():  # the straight plan is broken where made: the fallback
            kinds += [e.kind for e in rp.step(PARK, covered, dt).events]
            assert time.monotonic() < end
        go.touch()
        while not {"goal_occupied", "fallback_failed"} & set(kinds):
            kinds += [e.kind for e in rp.step(PARK, FAR, dt).events]
            assert time.monotonic() < end
        assert "fallback_failed" not in kinds and kinds.count("goal_occupied") == 1
        assert rp.goal_waits == 1 and rp.fallback_failures == 0 and rp.fallbacks == 0


def test_sync_mode_is_the_default_and_starts_nothing() -> None:
    before = plan_workers()
    rp = Replanner(ARM, GOAL, StraightPlanner(ARM), None)
    rp.step(PARK, FAR, 0.01)
    assert rp.params.fallback_mode == "sync" and rp.strip is not None
    assert plan_workers() == before
    rp.close()


@pytest.mark.parametrize("worker", ASYNC_FALLBACK_MODES)
def test_nothing_runs_after_close_or_an_exception_inside_the_context(worker):
    before = plan_workers()
    rp = asynchronous(Sleepy(StraightPlanner(ARM), 0.3), None, worker)
    rp.step(PARK, FAR, 0.01)  # a plan is being made
    assert len(plan_workers()) == len(before) + 1
    rp.close()
    assert plan_workers() == before
    with pytest.raises(InputError, match="closed"):
        rp.step(PARK, FAR, 0.01)
    with pytest.raises(RuntimeError, match="boom"):
        with asynchronous(Sleepy(StraightPlanner(ARM), 0.3), None, worker) as rp:
            rp.step(PARK, FAR, 0.01)
            raise RuntimeError("boom")
    assert plan_workers() == before


@pytest.mark.parametrize("worker", ASYNC_FALLBACK_MODES)
def test_a_strip_made_beside_the_loop_takes_the_replanners_speed_limit(worker):
    """The worker builds its strips with the replanner's one joint speed limit: the followed
    strip's time stamps are its node steps at 0.5 rad/s (an independent sum)."""
    dt = 0.01
    with asynchronous(StraightPlanner(ARM), None, worker, max_joint_speed=0.5) as rp:
        rp.step(PARK, FAR, dt)
        for _ in range(10_000):
            if rp.strip is not None:
                break
            rp.catch_up()
            rp.step(PARK, FAR, dt)
        strip = rp.strip
        assert strip is not None and strip.max_joint_speed == 0.5 == rp.max_joint_speed
        steps = np.abs(np.diff(strip.configs, axis=0)).max(axis=1)
        assert strip.times[-1] == pytest.approx(steps.sum() / 0.5)


@pytest.mark.parametrize(
    ("old", "kind"), [({}, "process"), ({"fallback_worker": "thread"}, "thread")]
)
def test_the_old_async_spelling_still_starts_its_worker(old, kind):
    """``fallback_mode="async"`` (with the deprecated ``fallback_worker``) warns and runs the
    plans beside the loop in the worker it named, as before."""
    before = plan_workers()
    with pytest.warns(DeprecationWarning, match="deprecated"):
        rp = Replanner(
            ARM, GOAL, StraightPlanner(ARM), None, fallback_mode="async", lookahead=None, **old
        )  # fmt: skip (the lookahead's search has its own)
    with rp:
        assert rp.params.fallback_mode == kind
        (new,) = [w for w in plan_workers() if w not in before]
        assert isinstance(new, threading.Thread) == (kind == "thread")
    assert plan_workers() == before


class Raising:
    """Wraps a controller; raises RuntimeError at step ``at``, or sends this process a real
    SIGINT there (``sigint=True``)."""

    def __init__(self, inner, at: int, sigint: bool = False) -> None:
        self.inner, self.at, self.sigint, self.k = inner, at, sigint, 0

    def step(self, q, scene, dt):
        self.k += 1
        if self.k == self.at:
            if not self.sigint:
                raise RuntimeError("controller bug")
            os.kill(os.getpid(), signal.SIGINT)
        return self.inner.step(q, scene, dt)

    def __getattr__(self, name):
        return getattr(self.inner, name)


@pytest.mark.parametrize("worker", ASYNC_FALLBACK_MODES)
@pytest.mark.parametrize("sigint", [False, True], ids=["exception", "ctrl-c"])
def test_an_episode_leaves_nothing_running_after_an_exception_or_ctrl_c(worker, sigint):
    """Every leg's replanner has a worker (measured latency: async); a failing step or a Ctrl-C
    in the middle of the episode ends it and every worker is gone."""
    before = plan_workers()
    made: list[Replanner] = []

    def factory(arm, goal, config):
        rp = elastic_controller(arm, goal, config)
        rp.close()  # rebuilt with the worker under test
        made.append(Replanner(arm, goal, rp.planner, rp.fallback,
                              rp.params.replace(fallback_mode=worker)))  # fmt: skip
        return Raising(made[-1], at=150, sigint=sigint)

    cfg = EpisodeConfig(mode="crossing", n_obstacles=4, seed=0, duration=5.0, latency="measured")
    if sigint:
        r = run_episode(cfg, controller_factory=factory)
        assert r.interrupted
    else:
        with pytest.raises(RuntimeError, match="controller bug"):
            run_episode(cfg, controller_factory=factory)
    assert made and all(m.params.fallback_mode == worker for m in made)
    assert plan_workers() == before


@pytest.mark.parametrize("worker", ASYNC_FALLBACK_MODES)
def test_a_ctrl_c_while_the_first_controller_is_built_ends_the_episode_after_one_step(worker):
    """A real SIGINT while the first leg's replanner is built (its worker already started): it
    is deferred as one between ticks is, so the episode ends after its first step, interrupted,
    with that worker gone. (A planner process of an episode exists only while Ctrl-C is
    deferred: what the campaign's Ctrl-C test waits for, tests/test_bench_campaign.py.)"""
    before = plan_workers()

    def factory(arm, goal, config):
        rp = elastic_controller(arm, goal, config)
        rp.close()  # rebuilt with the worker under test
        made = Replanner(arm, goal, rp.planner, rp.fallback,
                         rp.params.replace(fallback_mode=worker))  # fmt: skip
        os.kill(os.getpid(), signal.SIGINT)
        return made

    cfg = EpisodeConfig(mode="crossing", n_obstacles=4, seed=0, duration=5.0, latency="measured")
    try:
        r = run_episode(cfg, controller_factory=factory)
    except KeyboardInterrupt:
        pytest.fail("the Ctrl-C escaped the episode")
    assert r.interrupted and len(r.tick_ms) == 1 and r.ticks >= 1
    assert plan_workers() == before
