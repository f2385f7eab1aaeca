"""The lookahead's parts: its parameters, the cheap candidates, the search role, the Replanner's
``lookahead=`` argument and its events (elastic.control.lookahead, .continuations, .search)."""

from __future__ import annotations

import numpy as np
import pytest

from bezier.paper import GOAL, PARK
from elastic import Circle, InputError, PlanarArm, Replanner, Scene
from elastic.control import continuations as cont
from elastic.control.events import EVENT_KINDS, Event
from elastic.control.planning import PlanRequest, run_plan
from elastic.control.search import ContinuationPlanner, ContinuationSearch
from elastic.errors import UnknownOptionError
from elastic.planners.global_planner import GlobalPlanner
from elastic.planners.trajectory import Trajectory
from elastic.spacetime import (
    DEFAULT_MARGIN,
    LookaheadParams,
    Margin,
    SpaceTimePlanner,
    TimedMotion,
    certify_continuation,
)
from sim.schema import EVENT_LEVELS
from tests.limited_arm import limited_arm
from tests.spacetime_dense import dense_margin

ARM = PlanarArm((10.0, 7.0), link_radius=0.1)
P, G = np.asarray(PARK), np.asarray(GOAL)


class Straight:
    """A planner double: the straight joint-space line (no obstacles in these tests' way)."""

    def plan(self, start: np.ndarray, goal: np.ndarray, scene: Scene) -> Trajectory:
        return Trajectory(np.linspace(start, goal, 12))


def test_params_validate_and_replace() -> None:
    p = LookaheadParams()
    assert p.horizon >= 1.5 and p.margin == DEFAULT_MARGIN and p.plan_horizon > p.horizon
    assert p.replace(horizon=2.0).horizon == 2.0
    bad_values = [
        {"horizon": 0.0}, {"slack": -1.0}, {"row_dt": float("nan")}, {"escapes": -1},
        {"margin": 0.1}, {"search": 1}, {"search_slack": ()}, {"resolution_deg": 0.0},
    ]  # fmt: skip
    for bad in bad_values:
        with pytest.raises(InputError):
            LookaheadParams(**bad)  # type: ignore[arg-type]
    with pytest.raises(UnknownOptionError):
        p.replace(horizont=1.0)
    with pytest.raises(InputError):
        Replanner(ARM, G, Straight(), None, lookahead=1.5)  # type: ignore[arg-type]


def test_event_kinds_have_levels() -> None:
    for kind in ("lookahead", "lookahead_search", "lookahead_lost"):
        assert kind in EVENT_KINDS and kind in EVENT_LEVELS
    Event("lookahead_lost", 0.0, "x")


def test_path_tail_keeps_the_speed_limit_and_covers_the_duration() -> None:
    path = np.array([P + 0.3 * (G - P), P + 0.6 * (G - P), G])
    tail = cont.path_tail(P, path, 1.0, 1.8, 0.1)
    assert 1.8 <= tail.duration < 1.9
    assert np.all(tail.speeds() <= 1.0 + 1e-9)
    np.testing.assert_allclose(tail.end, G)  # |G - P|_inf = 0.785 rad: reached, then held
    short = cont.path_tail(P, path, 0.25, 1.8, 0.1)  # too slow to arrive: cut at 1.8 s
    assert short.duration == pytest.approx(1.8)
    np.testing.assert_allclose(np.abs(short.end - P).max(), 0.25 * 1.8, atol=1e-9)


def test_prefixed_candidate_starts_at_q0_and_commands_q1() -> None:
    q1 = P + 0.01
    motion = cont.prefixed(P, 0.01, cont.hold_tail(q1, 1.8, 0.1))
    np.testing.assert_array_equal(motion.start, P)
    np.testing.assert_allclose(motion.at(0.01), q1)
    assert 1.81 <= motion.duration < 1.91


def test_remaining_path_is_what_lies_beyond_the_commanded_step() -> None:
    path = np.linspace(P, G, 11)  # |step|_inf 0.0785 rad
    q1 = P + 0.1 * (G - P) * 1.5  # 1.5 steps along
    rest = cont.remaining_path(path, P, q1)
    np.testing.assert_array_equal(rest, path[2:])


def test_escapes_stay_inside_the_joint_limits() -> None:
    arm = limited_arm((10.0, 7.0), [(1.0, 1.7), (0.5, 1.0)])
    q0 = np.array([1.65, 0.55])
    dirs = cont.escape_directions(np.array([3.0, -1.0]), np.eye(2), 5)
    np.testing.assert_allclose(dirs[0], [1.0, -1.0 / 3.0])
    for d in dirs:
        motion = cont.escape(arm, q0, d, 1.0, 0.3, 1.8, 0.1)
        assert np.all(arm.within_limits(motion.configs))
        assert 1.8 <= motion.duration < 1.9


@pytest.mark.parametrize(
    ("move", "end", "row_dt"),
    [(0.3, 1.81, 0.1), (0.3, 1.8, 0.1), (0.25, 2.0, 0.07), (0.3, 0.3, 0.1), (0.5, 0.2, 0.1)],
)
def test_escapes_at_once_are_the_escapes_one_by_one(move: float, end: float, row_dt: float) -> None:
    """The batched escapes are :func:`escape`'s motions exactly (held, exactly at the end, cut),
    on an arm with joint limits too."""
    rng = np.random.default_rng(4)
    dirs = np.vstack((rng.uniform(-1.0, 1.0, (4, 2)), np.eye(2), -np.eye(2)))
    for arm in (ARM, limited_arm((10.0, 7.0), [(-1.0, 1.0), (-0.5, 2.0)])):
        q0 = np.array([0.9, -0.4])
        got = cont.escapes(arm, q0, dirs, 1.5, move, end, row_dt)
        assert len(got) == len(dirs)
        for d, motion in zip(dirs, got, strict=True):
            want = cont.escape(arm, q0, d, 1.5, move, end, row_dt)
            assert np.array_equal(motion.times, want.times)
            assert np.array_equal(motion.configs, want.configs)


def test_the_search_role_answers_a_timed_motion_through_run_plan() -> None:
    sweep = SpaceTimePlanner(ARM, 1.0, 4.0, 1.0)
    scene = Scene([Circle((-14.0, 9.0), 1.0, (0.5, 0.0))])
    request = PlanRequest(1, "spacetime", P, G, scene, 0.0, 0.0)
    outcome = run_plan(ContinuationPlanner((sweep,), Margin()), request, ARM, None)
    assert outcome.error is None and outcome.trajectory is None and outcome.motion is not None
    assert certify_continuation(ARM, scene, outcome.motion, Margin()).ok
    blocked = Scene([Circle(ARM.fk(P)[2], 1.0)])  # the start itself is in collision
    failed = run_plan(ContinuationPlanner((sweep,), Margin()),
                      PlanRequest(2, "spacetime", P, G, blocked, 0.0, 0.0), ARM, None)  # fmt: skip
    assert failed.motion is None and failed.reason and failed.error is None


@pytest.mark.parametrize("mode", ["sync", "thread"])
def test_the_search_service_sync_and_beside_the_loop(mode: str) -> None:
    from elastic.control.planning import StripFactory
    from elastic.params import StripParams

    params = LookaheadParams(resolution_deg=4.0, search_slack=(0.1,))
    search = ContinuationSearch(ARM, G, 1.0, params, mode, StripFactory(StripParams(), 1.0))
    try:
        assert search.due(0.0) and search.poll(0.0) is None
        search.submit(P, Scene([]), 0.0)
        if mode == "sync":
            got = search.poll(0.0)
        else:
            assert not search.due(0.0)
            search.catch_up(100.0)
            got = search.poll(100.0)
        assert got is not None and got[1].motion is not None
        np.testing.assert_allclose(got[1].motion.end, G)  # free space: it reaches the goal
        assert search.searches == search.found == 1 and not search.due(0.1)
    finally:
        search.close()


def test_default_replanner_commits_a_continuation_and_reports_the_margin() -> None:
    scene = Scene([Circle((-12.0, 12.0), 1.0, (0.5, -0.5))])
    rp = Replanner(ARM, G, Straight(), None)
    myopic = Replanner(ARM, G, Straight(), None, lookahead=None)
    assert rp.lookahead == LookaheadParams() and myopic.lookahead is None
    cmd = rp.step(P, scene, 0.01)
    lookahead = [e for e in cmd.events if e.kind == "lookahead"]
    assert lookahead and "margin" in lookahead[0].message and lookahead[0].reason == "strip"
    motion = rp.continuation
    assert motion is not None and motion.duration >= 0.01 + rp.lookahead.horizon - 1e-9
    np.testing.assert_array_equal(motion.start, P)
    np.testing.assert_allclose(motion.at(0.01), cmd.q)
    worst, _ = dense_margin(ARM, scene, motion.times, motion.configs, step=5e-3,
                            accel=DEFAULT_MARGIN.accel)  # fmt: skip
    assert worst > 0.0
    assert myopic.continuation is None and myopic.invariant_losses == 0
    np.testing.assert_array_equal(myopic.step(P, scene, 0.01).q, cmd.q)  # free: the same step


def test_a_start_without_continuation_loses_the_invariant_once_and_counts_it() -> None:
    """A disc already on the arm: nothing certifies; the myopic step is taken, one event."""
    scene = Scene([Circle(ARM.fk(P)[2], 0.5)])
    rp = Replanner(ARM, G, GlobalPlanner(ARM, 5.0), None,
                   lookahead=LookaheadParams(search=False))  # fmt: skip
    kinds = [e.kind for _ in range(3) for e in rp.step(P, scene, 0.01).events]
    assert kinds.count("lookahead_lost") == 1 and rp.invariant_losses == 1
    assert rp.continuation is None


def test_following_the_stored_continuation_when_the_proposal_has_none() -> None:
    """A static disc 0.08 ahead of the tip and a proposed step that ends 0.03 from it, inside
    the margin ε = 0.05: no tail from the step certifies, so the stored continuation (backing
    away), re-checked against the scene, is followed: its next row is the command."""
    rp = Replanner(ARM, G, Straight(), None, lookahead=LookaheadParams(search=False, escapes=0))
    la = rp._lookahead
    assert la is not None
    la.continuation = TimedMotion(np.array([0.0, 0.5, 2.5]), np.stack((P, P - 0.3, P - 0.3)))
    tip = ARM.fk(P)[2]
    ahead = ARM.fk(P + 1e-4 * (G - P))[2] - tip
    ahead /= np.linalg.norm(ahead)
    scene = Scene([Circle(tip + (0.1 + 1.0 + 0.08) * ahead, 1.0)])
    q1 = P + 0.003 * (G - P) / np.abs(G - P).max()
    assert 0.0 < float(scene.clearance(ARM, q1)) < 0.05 < float(scene.clearance(ARM, P))
    events: list[Event] = []
    q, mode, cert = la.step(P, scene, 0.01, 0.0, float(scene.clearance(ARM, P)),
                            (q1, "follow", "robust"), None, False, events)  # fmt: skip
    assert (mode, la.kind, cert) == ("continue", "continue", "robust")
    np.testing.assert_allclose(q, P - 0.3 * 0.01 / 0.5)
    assert [e.reason for e in events if e.kind == "lookahead"] == ["continue"]
    # the step itself is the one taken when the disc is not there
    q, mode, _ = la.step(P, Scene([]), 0.01, 0.01, np.inf, (q1, "follow", "robust"), None,
                         False, [])  # fmt: skip
    assert mode == "follow" and la.kind == "hold"
    np.testing.assert_array_equal(q, q1)


@pytest.mark.parametrize("mode", ["process", "thread"])
def test_an_async_replanner_starts_its_search_worker_and_close_stops_it(mode: str) -> None:
    """Beside the loop, the search has its own worker of the plans' kind, started with the
    replanner (not in a tick) and stopped with it."""
    from tests.test_planning import plan_workers

    before = plan_workers()
    with Replanner(ARM, G, Straight(), None, fallback_mode=mode) as rp:
        new = [w for w in plan_workers() if w not in before]
        assert len(new) == 2  # the plans' worker and the search's
        rp.step(P, Scene([]), 0.01)
    assert plan_workers() == before
    with Replanner(ARM, G, Straight(), None, fallback_mode=mode, lookahead=None):
        assert len([w for w in plan_workers() if w not in before]) == 1
    assert plan_workers() == before
