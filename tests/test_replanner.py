"""Tests of the replanning loop (elastic.control.replanner) in a tiny moving world, against the
oracle.

Safety is checked independently of ``elastic``'s geometry: every executed motion ``q_now -> q`` is
split into sub-steps, and each sub-step is checked by the dense oracle (tests/oracle.py) against
the world's discs over that sub-step (the world reflects discs exactly at impacts, so within a
sub-step the motion is linear except across an impact).
"""

from __future__ import annotations

import copy
import dataclasses
import math

import numpy as np
import pytest

from elastic.control.command import Command
from elastic.control.events import EVENT_KINDS, Event
from elastic.control.replanner import Replanner
from elastic.errors import InputError, PlanningError, UnknownOptionError
from elastic.geometry.angles import wrap_angle
from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Circle, Scene
from elastic.params import ReplannerParams, StripParams
from elastic.planners.certify import certify_motion, certify_path
from elastic.planners.trajectory import Trajectory
from elastic.spacetime.params import LookaheadParams
from tests.moving_world import Disc, MovingWorld
from tests.nan_scene import NaNClearanceSceneDouble
from tests.oracle import min_clearance_dense

ARM = PlanarArm((10.0, 7.0))
PARK = np.array([np.pi / 2, np.pi / 4])
GOAL = np.array([3 * np.pi / 4, np.pi / 2])
SUBSTEPS = 8


class StraightPlanner:
    """Straight joint-space line (shortest way round each joint), certified on the static scene."""

    def __init__(self, arm: PlanarArm, step: float = np.radians(5.0)) -> None:
        self.arm, self.step = arm, step

    def plan(self, start, goal, scene):
        start = np.asarray(start, float)
        end = start + wrap_angle(np.asarray(goal, float) - start)
        traj = Trajectory(np.stack((start, end))).resample(self.step)
        if not certify_path(self.arm, scene, traj.configs).ok:
            raise PlanningError("straight line blocked")
        return traj


class FailingPlanner:
    def plan(self, start, goal, scene):
        raise PlanningError("always fails")


def global_planner():
    cspace = pytest.importorskip(
        "elastic.planners.global_planner",
        reason="elastic.planners.global_planner (GlobalPlanner) missing",
    )
    return cspace.GlobalPlanner(ARM)


def run(rp: Replanner, world: MovingWorld, q0, ticks: int, dt: float) -> dict:
    """Run the loop; check the speed limit every tick and every motion with the oracle.

    Each motion ``q_now -> q`` is checked against the discs moving linearly from the tick's
    snapshot; in a tick where some disc bounced, it is re-checked in ``SUBSTEPS`` pieces against
    the world replayed piece by piece (an impact inside a piece is off by at most 2 v dt/SUBSTEPS).
    """
    q = np.array(q0, float)
    limit = rp.max_joint_speed * dt
    worst, events, commands, reached = math.inf, [], [], False
    for _ in range(ticks):
        scene = world.snapshot()
        cmd = rp.step(q, scene, dt)
        assert isinstance(cmd, Command)
        assert np.max(np.abs(cmd.q - q)) <= limit * (1 + 1e-9)
        np.testing.assert_allclose(cmd.qdot, (cmd.q - q) / dt, atol=1e-12)
        before = copy.deepcopy(world)
        world.step(dt)
        if all(
            np.array_equal(a.velocity, b.velocity)
            for a, b in zip(before.discs, world.discs, strict=True)
        ):
            worst = min(worst, min_clearance_dense(ARM, scene, [q, cmd.q], [0.0, dt]))
        else:
            h = dt / SUBSTEPS
            for k in range(SUBSTEPS):
                qa = q + (cmd.q - q) * (k / SUBSTEPS)
                qb = q + (cmd.q - q) * ((k + 1) / SUBSTEPS)
                c = min_clearance_dense(ARM, before.snapshot(), [qa, qb], [0.0, h])
                worst = min(worst, c)
                before.step(h)
        events.extend(cmd.events)
        commands.append(cmd)
        q = cmd.q
        reached |= rp.done
    return dict(worst=worst, events=events, commands=commands, reached=reached, q=q)


def check_events(events: list[Event], dt: float) -> None:
    times = [e.time for e in events]
    assert times == sorted(times)
    for e in events:
        assert e.kind in EVENT_KINDS and isinstance(e.message, str) and e.message
        assert abs(e.time / dt - round(e.time / dt)) < 1e-6  # on the replanner's tick clock
        if e.kind in ("plan", "fallback_planned"):
            assert e.planner and e.seconds is not None and e.seconds >= 0
        if e.kind in ("strip_broken", "fallback_failed", "goal_occupied"):
            assert e.reason
        if e.kind == "goal_occupied":
            assert e.message.startswith("goal occupied, waiting")
    with pytest.raises(dataclasses.FrozenInstanceError):
        events[0].kind = "plan"  # type: ignore[misc]


# ----------------------------------------------------------------------------- validation
def test_bad_parameters_raise() -> None:
    p = StraightPlanner(ARM)
    with pytest.raises(UnknownOptionError) as info:
        Replanner(ARM, GOAL, p, p, speed=2.0)
    for name in ("goal_tolerance", "evade_distance", "retry_interval", "escape_horizon", "strip"):
        assert name in str(info.value)
    with pytest.raises(UnknownOptionError, match="repulsion_gain"):  # a strip field: says where
        Replanner(ARM, GOAL, p, p, repulsion_gain=0.01)
    bad = [
        dict(max_joint_speed=0.0),
        dict(max_joint_speed=-1.0),
        dict(goal_tolerance=0.0),
        dict(slow_distance=math.nan),
        dict(min_speed_fraction=1.5),
        dict(evade_distance=-0.1),
        dict(retry_interval=-1.0),
        dict(max_halvings=1.5),
        dict(strip="fast"),
        dict(keep_tolerance=-1.0),
        dict(escape_stops=(math.nan,)),
    ]
    for kw in bad:
        with pytest.raises(InputError):
            Replanner(ARM, GOAL, p, p, **kw)
    for kw in (dict(sweeps=-1), dict(bubble_overlap=2.0)):
        with pytest.raises(InputError):
            Replanner(ARM, GOAL, p, p, strip=StripParams(**kw))
    with pytest.raises(InputError):
        Replanner(ARM, GOAL, p, p, 1.0)  # params must be a ReplannerParams
    with pytest.raises(InputError):
        Replanner(ARM, [1.0, 2.0, 3.0], p, p)
    with pytest.raises(InputError):
        Replanner(ARM, GOAL, object(), p)
    rp = Replanner(ARM, GOAL, p, None)
    for args in [(PARK, Scene(), 0.0), (PARK, Scene(), -0.1), ([1.0], Scene(), 0.1)]:
        with pytest.raises(InputError):
            rp.step(*args)
    with pytest.raises(InputError):
        rp.step(PARK, [Circle((0, 0), 1)], 0.1)
    with pytest.raises(UnknownOptionError):
        Event("teleport", 0.0, "no such kind")


def _time_to_goal(strip) -> float:
    """s along the strip at ``v``: ``sum_j |q_{j+1} - q_j|_inf / v``, from its nodes."""
    return float(np.abs(np.diff(strip.configs, axis=0)).max(axis=1).sum() / strip.max_joint_speed)


def test_strip_params_pass_through_and_speed_is_shared() -> None:
    """One speed limit: the replanner's, read by the strips it builds (their time stamps)."""
    p = StraightPlanner(ARM)
    rp = Replanner(ARM, GOAL, p, p, max_joint_speed=2.0, strip=StripParams(sweeps=1, max_step=0.02))
    assert rp.params.strip.sweeps == 1 and rp.params.strip.max_step == 0.02
    assert rp.max_joint_speed == 2.0 == rp.params.max_joint_speed
    rp.step(PARK, Scene(), 0.02)
    assert rp.strip is not None and rp.strip.params == rp.params.strip
    assert rp.strip.max_joint_speed == 2.0
    assert rp.strip.times[-1] == pytest.approx(_time_to_goal(rp.strip))
    assert "strip" in {f.name for f in dataclasses.fields(ReplannerParams)}


def test_params_object_and_overrides_combine() -> None:
    p = StraightPlanner(ARM)
    base = ReplannerParams(max_joint_speed=0.5, retry_interval=0.2)
    rp = Replanner(ARM, GOAL, p, None, base, goal_tolerance=0.01)
    assert rp.params == base.replace(goal_tolerance=0.01)
    assert rp.max_joint_speed == 0.5
    rp.step(PARK, Scene(), 0.02)
    assert rp.strip is not None and rp.strip.max_joint_speed == 0.5
    assert Replanner(ARM, GOAL, p, None).params == ReplannerParams()


def test_a_deprecated_strip_speed_does_not_override_the_replanners() -> None:
    """As before the move, a StripParams(max_joint_speed=...) inside the replanner's params is
    not its limit: the strips take the replanner's."""
    with pytest.warns(DeprecationWarning):
        strip = StripParams(max_joint_speed=0.25)
    rp = Replanner(ARM, GOAL, StraightPlanner(ARM), None, max_joint_speed=2.0, strip=strip)
    rp.step(PARK, Scene(), 0.02)
    assert rp.strip is not None and rp.strip.max_joint_speed == 2.0 == rp.max_joint_speed


# ----------------------------------------------------------------------------- the motion
def test_empty_scene_full_speed_to_goal_then_done_once() -> None:
    dt = 0.02
    rp = Replanner(ARM, GOAL, StraightPlanner(ARM), None, max_joint_speed=1.0)
    out = run(rp, MovingWorld([]), PARK, 60, dt)
    kinds = [e.kind for e in out["events"] if not e.kind.startswith("lookahead")]
    assert kinds == ["plan", "goal_reached"]
    assert rp.done and rp.plans == 1 and rp.breaks == 0 and rp.fallbacks == 0
    np.testing.assert_allclose(wrap_angle(out["q"] - GOAL), 0.0, atol=1e-12)
    # Full speed (max-norm) on every tick until the goal is within one step.
    steps = [np.max(np.abs(c.qdot)) * dt for c in out["commands"]]
    remaining = np.max(np.abs(GOAL - PARK))
    full = int(remaining // dt)
    np.testing.assert_allclose(steps[: full - 1], dt, rtol=1e-9)
    assert all(c.certified for c in out["commands"])
    assert {c.mode for c in out["commands"][: full - 1]} == {"follow"}
    assert out["commands"][-1].mode == "goal"
    check_events(out["events"], dt)


def test_walks_across_several_nodes_in_one_tick() -> None:
    """A strip with nodes much closer than the step: the command still moves the full step."""
    dt = 0.1
    planner = StraightPlanner(ARM, step=np.radians(0.5))
    rp = Replanner(ARM, GOAL, planner, None, max_joint_speed=1.0)
    cmd = rp.step(PARK, Scene(), dt)
    assert rp.strip is not None
    np.testing.assert_allclose(np.max(np.abs(cmd.q - PARK)), 0.1, rtol=1e-9)
    # The command lies on the straight line PARK -> GOAL (the strip's path).
    d = (GOAL - PARK) / np.max(np.abs(GOAL - PARK))
    np.testing.assert_allclose(cmd.q, PARK + 0.1 * d, atol=1e-9)


def test_slows_down_near_obstacles() -> None:
    """Clearance below slow_distance scales the step, never below min_speed_fraction."""
    dt = 0.02
    mid = 0.5 * (PARK + GOAL)
    tip = ARM.end_effector(mid)
    # A static disc beside the path's midpoint, about 1.4 units from the arm there.
    away = tip / np.linalg.norm(tip)
    scene = Scene([Circle(tip + 2.4 * away, 1.0)])
    kw = dict(slow_distance=3.0, min_speed_fraction=0.2, evade_distance=0.0, evade_horizon=0.0)
    rp = Replanner(ARM, GOAL, StraightPlanner(ARM), None, **kw)
    q = PARK.copy()
    for _ in range(80):
        cmd = rp.step(q, scene, dt)
        step = np.max(np.abs(cmd.q - q))
        if cmd.mode == "follow":
            c = float(np.min(rp.strip.clearance[:2]))
            assert step <= dt * max(0.2, min(1.0, c / 3.0)) * (1 + 1e-9) + 1e-12
            assert step >= 0.2 * dt * (1 - 1e-9) or rp.strip.configs.shape[0] <= 2
        q = cmd.q
    assert rp.done


# ----------------------------------------------------------------------------- moving world
def test_moving_world_episodes_are_safe_and_mostly_reach_the_goal() -> None:
    fallback = global_planner()
    dt, ticks, episodes = 0.04, 250, 12
    reached = fallback_runs = 0
    for seed in range(episodes):
        count = 3 + seed % 2  # 3 or 4 discs
        world = MovingWorld.random(seed, count, speed=(1.0, 2.0), arm=ARM, keep_clear=[PARK, GOAL])
        rp = Replanner(ARM, GOAL, StraightPlanner(ARM), fallback)
        out = run(rp, world, PARK, ticks, dt)
        assert out["worst"] > 0.0, f"episode {seed}: contact (oracle clearance {out['worst']})"
        assert all(c.certified for c in out["commands"]), f"episode {seed}: uncertified hold"
        check_events(out["events"], dt)
        assert out["events"][0].kind in ("plan", "fallback_planned")
        assert rp.plans == rp.fallbacks + (out["events"][0].kind == "plan")
        reached += out["reached"]
        fallback_runs += rp.fallbacks + rp.fallback_failures
    assert reached >= 0.75 * episodes
    assert fallback_runs >= 1  # the random episodes exercise the fallback too


@pytest.mark.parametrize("lookahead", [None, LookaheadParams()], ids=["myopic", "lookahead"])
def test_evades_an_obstacle_coming_at_the_resting_arm(lookahead: LookaheadParams | None) -> None:
    """At the goal, a disc heads straight for the forearm; holding would be hit. The myopic
    controller evades; with the lookahead the arm follows an escape or its continuation."""
    dt = 0.04
    elbow, tip = ARM.fk(GOAL)[1:]
    mid = 0.5 * (elbow + tip)
    normal = np.array([-(tip - elbow)[1], (tip - elbow)[0]]) / 7.0
    start = mid + 6.0 * normal
    world = MovingWorld([Disc(start, 1.5, -2.0 * normal)], half=40.0)
    # Holding still would collide: the disc crosses the forearm.
    assert min_clearance_dense(ARM, world.snapshot(), [GOAL, GOAL], [0.0, 4.0]) < 0
    rp = Replanner(ARM, GOAL, StraightPlanner(ARM), None, lookahead=lookahead)
    out = run(rp, world, GOAL, 150, dt)
    kinds = [e.kind for e in out["events"]]
    assert kinds[:2] == ["plan", "goal_reached"]
    assert out["worst"] > 0.0
    if lookahead is None:
        assert "evade" in kinds and rp.evasions >= 1
    else:
        assert {"evade", "continue"} & {c.mode for c in out["commands"]}
    check_events(out["events"], dt)


@pytest.mark.parametrize("lookahead", [None, LookaheadParams()], ids=["myopic", "lookahead"])
def test_held_arm_dodges_two_discs_converging_on_the_forearm(
    lookahead: LookaheadParams | None,
) -> None:
    """No plan at all (safe mode: the arm only holds or evades). Two fast discs (2/s) converge on
    the forearm at PARK from below and from above, so a pure single-axis step looks as bad as
    holding over the short horizon; holding would be hit. The evasion must find a dodge (ranked
    over escape_horizon, combined joint motions among the candidates) and keep it up: the
    oracle finds no contact and every motion is certified."""
    dt = 0.02
    discs = [
        Disc((-3.9, 11.2), 0.9, (1.96, 0.38)),
        Disc((-3.6, 16.2), 0.9, (-1.33, -1.49)),
    ]
    world = MovingWorld(discs, half=40.0, pedestal=2.0)
    assert min_clearance_dense(ARM, world.snapshot(), [PARK, PARK], [0.0, 2.0]) < 0
    rp = Replanner(ARM, PARK + np.array([0.0, 1.5]), FailingPlanner(), FailingPlanner(),
                   lookahead=lookahead)  # fmt: skip
    out = run(rp, world, PARK, 100, dt)
    assert out["worst"] > 0.0, f"contact (oracle clearance {out['worst']})"
    assert all(c.certified for c in out["commands"])
    assert rp.strip is None
    assert rp.evasions >= 1 if lookahead is None else rp.invariant_losses == 0
    assert np.max(np.abs(out["q"] - PARK)) > 0.2  # it really moved out of the way
    check_events(out["events"], dt)


class RecordingPlanner:
    """Wraps a planner; records ``(clock(), succeeded)`` for every call (clock set by the test)."""

    def __init__(self, inner) -> None:
        self.inner, self.calls, self.clock = inner, [], lambda: 0.0

    def plan(self, start, goal, scene):
        try:
            traj = self.inner.plan(start, goal, scene)
        except PlanningError:
            self.calls.append((self.clock(), False))
            raise
        self.calls.append((self.clock(), True))
        return traj


def test_fallback_after_goal_covered_retries_until_free() -> None:
    """A disc parks on the goal for 1.5 s: both planners fail. The replanner says once that the
    goal is occupied (``goal_occupied``, no ``fallback_failed``), retries in safe mode every
    ``retry_interval`` without another event, then plans once the goal is free and arrives."""
    fallback = RecordingPlanner(global_planner())
    dt, retry = 0.04, 0.4
    tip = ARM.end_effector(GOAL)
    out_dir = tip / np.linalg.norm(tip)
    world = MovingWorld([Disc(tip, 1.0, 2.0 * out_dir, release=1.5, stop=4.0)], half=40.0)
    rp = Replanner(ARM, GOAL, StraightPlanner(ARM), fallback, retry_interval=retry)
    fallback.clock = lambda: rp.time
    out = run(rp, world, PARK, 150, dt)
    kinds = [e.kind for e in out["events"]]
    assert kinds[0] == "goal_occupied"
    assert kinds.count("goal_occupied") == 1 and "fallback_failed" not in kinds
    assert out["events"][0].message.startswith("goal occupied, waiting")
    assert "hold" in kinds
    fails = [t for t, ok in fallback.calls if not ok]
    assert len(fails) >= 3
    assert np.all(np.diff(fails) >= retry - 1e-9)
    i = kinds.index("fallback_planned")
    assert out["events"][i].time > 1.5
    assert "goal_reached" in kinds[i:]
    assert out["worst"] > 0.0
    assert rp.fallback_failures == 0 and rp.goal_waits == 1 and rp.fallbacks >= 1
    check_events(out["events"], dt)


def test_a_fallback_failure_with_the_goal_free_is_reported_every_time() -> None:
    """Only an occupied goal silences the retries: a fallback that fails on a free goal says so
    at each retry (the arm starts in contact, so no plan can start)."""
    scene = Scene([Circle(ARM.end_effector(PARK), 1.0)])
    rp = Replanner(ARM, GOAL, FailingPlanner(), FailingPlanner(), retry_interval=0.09)
    events = [e for _ in range(15) for e in rp.step(PARK, scene, 0.02).events]
    fails = [e.time for e in events if e.kind == "fallback_failed"]
    np.testing.assert_allclose(fails, [0.02, 0.12, 0.22])  # retries due at 0.11, 0.21, 0.31
    assert rp.fallback_failures == 3
    assert "goal_occupied" not in [e.kind for e in events] and rp.goal_waits == 0


def test_strip_broken_by_an_obstacle_appearing_on_it_replans_with_the_fallback() -> None:
    """A disc appears on the strip ahead of the arm: the strip breaks, the fallback goes around
    it, and the arm arrives without touching it."""
    fallback = global_planner()
    dt = 0.04
    mid = 0.5 * (PARK + GOAL)
    center = ARM.fk(mid)[1:].mean(axis=0)  # the forearm's middle halfway along the straight path
    world = MovingWorld([Disc(center, 1.5, (0.0, 0.0), appear=0.1)], half=40.0)
    rp = Replanner(ARM, GOAL, StraightPlanner(ARM), fallback)
    out = run(rp, world, PARK, 200, dt)
    kinds = [e.kind for e in out["events"]]
    assert kinds[0] == "plan"
    assert "strip_broken" in kinds
    i = kinds.index("strip_broken")
    assert kinds[i + 1] == "fallback_planned"
    assert out["events"][i + 1].planner == type(fallback).__name__
    assert rp.breaks >= 1 and rp.fallbacks >= 1 and rp.plans == 1 + rp.fallbacks
    assert out["reached"]
    assert out["worst"] > 0.0
    check_events(out["events"], dt)


def test_no_certified_motion_means_hold() -> None:
    """Starting in contact: nothing can be certified; the arm holds and says so."""
    scene = Scene([Circle(ARM.end_effector(PARK), 1.0)])
    rp = Replanner(ARM, GOAL, FailingPlanner(), FailingPlanner())
    cmd = rp.step(PARK, scene, 0.02)
    np.testing.assert_array_equal(cmd.q, PARK)
    assert cmd.mode == "hold" and not cmd.certified and cmd.status is None
    kinds = [e.kind for e in cmd.events]
    assert "lookahead_lost" in kinds and rp.invariant_losses == 1  # nothing certifies
    assert [k for k in kinds if not k.startswith("lookahead")] == ["fallback_failed", "hold"]
    assert cmd.events[-1].reason == "no certified motion"
    assert rp.strip is None and rp.trajectory is None and rp.plans == 0


def test_predicted_certificate_when_no_robust_motion_exists() -> None:
    """A fast disc (8/s) 0.05 from the upper arm's middle, moving away: no motion outruns a
    worst-case approach at 8/s (that point moves at most 5/s), so the robust test refuses every
    motion, but the constant-velocity prediction certifies one."""
    dt = 0.04
    base, elbow = ARM.fk(GOAL)[:2]
    normal = np.array([-(elbow - base)[1], (elbow - base)[0]]) / 10.0
    center = 0.5 * (base + elbow) + 1.05 * normal
    world = MovingWorld([Disc(center, 1.0, 8.0 * normal)], half=40.0, pedestal=0.5)
    rp = Replanner(ARM, GOAL, StraightPlanner(ARM), None)
    scene = world.snapshot()
    assert not certify_motion(ARM, scene, GOAL, GOAL, dt)
    out = run(rp, world, GOAL, 3, dt)
    first = out["commands"][0]
    assert first.certificate == "predicted" and first.certified
    assert out["commands"][-1].certificate == "robust"
    assert out["worst"] > 0.0


class CountingPlanner(StraightPlanner):
    """StraightPlanner that counts its calls."""

    def __init__(self, arm: PlanarArm) -> None:
        super().__init__(arm)
        self.calls = 0

    def plan(self, start, goal, scene):
        self.calls += 1
        return super().plan(start, goal, scene)


def test_goal_predicted_blocked_beyond_the_horizon_does_not_replan() -> None:
    """A disc forecast to cross the goal 1 s ahead (the horizon) while the slow arm needs ~3 s:
    the strip is blocked ahead, not broken, so the arm follows its certified prefix without
    calling the fallback; the motion stays certified and clear of the disc (oracle)."""
    dt = 0.04
    goal_ee = ARM.end_effector(GOAL)
    world = MovingWorld([Disc(goal_ee + np.array([4.0, 0.0]), 1.0, (-4.0, 0.0))], half=60.0)
    fallback = CountingPlanner(ARM)
    rp = Replanner(ARM, GOAL, StraightPlanner(ARM), fallback, max_joint_speed=0.25)
    out = run(rp, world, PARK, 5, dt)
    assert out["commands"][0].status.reason == "blocked ahead (predicted)"
    assert not out["commands"][0].status.broken
    kinds = [e.kind for e in out["events"]]
    assert "strip_broken" not in kinds and fallback.calls == 0 and rp.breaks == 0
    # along the prefix, or (the lookahead) the space-time plan asked for while it is blocked
    assert out["commands"][0].mode in ("follow", "continue")
    assert np.max(np.abs(out["q"] - PARK)) > 0.04  # it moved on
    assert out["worst"] > 0.0
    check_events(out["events"], dt)


def test_goal_occupied_on_the_way_the_arm_waits_near_it_then_arrives() -> None:
    """A disc lands on the goal while the arm is under way and stays for 2 s: no planner can
    reach the goal, so the arm follows the strip's certified part toward it (not holding where
    the goal was covered), never touches the disc (oracle), and arrives soon after it leaves.
    The event log says "goal occupied, waiting" once, not once per failed retry."""
    dt, release = 0.02, 2.0
    tip = ARM.end_effector(GOAL)
    out_dir = tip / np.linalg.norm(tip)
    disc = Disc(tip, 1.0, 3.0 * out_dir, release=release, stop=5.0, appear=0.2)
    world = MovingWorld([disc], half=40.0)
    fallback = RecordingPlanner(global_planner())
    rp = Replanner(ARM, GOAL, StraightPlanner(ARM), fallback, retry_interval=0.5)
    fallback.clock = lambda: rp.time
    q, covered_at, at_release, waited = PARK.copy(), None, None, []
    events: list[Event] = []
    for k in range(int(3.5 / dt)):
        t = k * dt
        scene = world.snapshot()
        cmd = rp.step(q, scene, dt)
        assert min_clearance_dense(ARM, scene, [q, cmd.q], [0.0, dt]) > 0.0
        events.extend(cmd.events)
        if covered_at is None and any(e.kind == "strip_broken" for e in cmd.events):
            covered_at = q.copy()
        if covered_at is not None and t < release:
            waited.append(cmd.mode)
            at_release = cmd.q.copy()
        world.step(dt)
        q = cmd.q
    kinds = [e.kind for e in events]
    assert covered_at is not None and "goal_occupied" in kinds
    # Said once; the retries while the goal stays occupied are silent.
    assert kinds.count("goal_occupied") == 1 and "fallback_failed" not in kinds
    assert sum(1 for t, ok in fallback.calls if not ok and t < release) >= 3
    assert at_release is not None
    left_when_covered = np.max(np.abs(wrap_angle(GOAL - covered_at)))
    left_at_release = np.max(np.abs(wrap_angle(GOAL - at_release)))
    assert left_at_release < 0.5 * left_when_covered  # it went on toward the occupied goal
    assert {"follow", "continue"} & set(waited)  # the strip, or the lookahead's plan that waits
    arrived = [e.time for e in events if e.kind == "goal_reached"]
    assert arrived and release < arrived[0] < release + 1.0
    check_events(events, dt)


def test_nan_clearance_is_never_certified() -> None:
    """A scene double whose clearances are all nan (a perception fault): nothing is planned and
    no motion is certified; the arm holds with certificate "none" and says why."""
    scene = NaNClearanceSceneDouble([Circle((40.0, 0.0), 1.0, (0.5, 0.0))])
    rp = Replanner(ARM, GOAL, StraightPlanner(ARM), StraightPlanner(ARM))
    for _ in range(5):
        cmd = rp.step(PARK, scene, 0.02)
        np.testing.assert_array_equal(cmd.q, PARK)
        assert cmd.mode == "hold" and cmd.certificate == "none" and not cmd.certified
        assert math.isnan(cmd.clearance)
        assert cmd.events[-1].kind == "hold" and cmd.events[-1].reason == "no certified motion"
    assert rp.plans == 0 and rp.strip is None


def test_goal_plus_a_whole_turn_is_not_the_goal():
    """Joint values are real numbers: an arm a full elbow turn from the goal is not done, and it
    is brought to the goal as given (the README example once ended at goal + 2 pi)."""
    from elastic.planners.global_planner import GlobalPlanner

    arm = PlanarArm((10.0, 7.0))
    goal = np.array([3 * np.pi / 4, np.pi / 2])
    rep = Replanner(arm, goal, GlobalPlanner(arm), None, max_joint_speed=1.0)
    q = goal + np.array([0.0, 2 * np.pi])
    for _ in range(1500):
        q = rep.step(q, Scene(), 0.01).q
        if rep.done:
            break
    assert rep.done
    assert np.max(np.abs(q - goal)) < rep.params.goal_tolerance
