"""ElasticStrip: the invariant against an independent dense oracle, deformation, breaks, bubbles."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.typing import NDArray

from elastic.errors import InputError, UnknownOptionError
from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Circle, Polygon, Scene
from elastic.params import StripParams
from elastic.planners.certify import certify_path
from elastic.planners.trajectory import Trajectory
from elastic.strip.elastic_strip import ElasticStrip
from elastic.strip.status import (
    BLOCKED_AHEAD,
    BROKEN_ATTACH,
    BROKEN_COLLISION,
    BROKEN_CONVERGENCE,
    BROKEN_GAP,
    BROKEN_GOAL,
    BROKEN_REASONS,
    STATUS_REASONS,
    StripStatus,
)
from tests.nan_scene import NaNClearanceSceneDouble
from tests.oracle import path_collides

ARM = PlanarArm((10.0, 7.0))
PARK = np.array([np.pi / 2, np.pi / 4])
GOAL = np.array([3 * np.pi / 4, np.pi / 2])
MID_EE = ARM.end_effector(0.5 * (PARK + GOAL))  # about (-10.8, 9.2), on the swept arc
OUT = MID_EE / np.linalg.norm(MID_EE)  # away from the base: the free side of the strip


def _line(n: int, a: np.ndarray = PARK, b: np.ndarray = GOAL) -> Trajectory:
    return Trajectory(np.linspace(a, b, n))


def _follow(strip: ElasticStrip, q: np.ndarray, dt: float, speed: float) -> np.ndarray:
    """The robot moves from ``q`` toward node 1 at the joint speed limit (max-norm)."""
    if len(strip.configs) < 2:
        return q
    d = strip.configs[1] - q
    big = np.max(np.abs(d))
    return strip.configs[1].copy() if big <= speed * dt else q + d * (speed * dt / big)


def _assert_invariant(strip: ElasticStrip, scene: Scene, q_now: np.ndarray) -> None:
    """ok means: free against the scene predicted at the nodes' times clamped to the horizon."""
    np.testing.assert_array_equal(strip.configs[0], q_now)
    np.testing.assert_array_equal(strip.configs[-1], strip.goal)
    tau = np.minimum(strip.times, strip.params.prediction_horizon)  # recomputed, not trusted
    np.testing.assert_array_equal(strip.prediction_times, tau)
    assert certify_path(ARM, scene, strip.configs, tau).ok
    assert strip.path_certified(scene)
    assert not path_collides(ARM, scene, strip.configs, tau)


def _assert_prefix_certified(strip: ElasticStrip, scene: Scene, q_now: np.ndarray) -> None:
    """Blocked ahead: the nodes before the blocked one are certified (oracle, clamped times)."""
    k = strip.certified_nodes
    assert 1 <= k == strip.status.node < len(strip.configs)
    assert not strip.status.broken
    np.testing.assert_array_equal(strip.configs[0], q_now)
    tau = np.minimum(strip.times, strip.params.prediction_horizon)
    assert certify_path(ARM, scene, strip.configs[:k], tau[:k]).ok
    assert not path_collides(ARM, scene, strip.configs[:k], tau[:k])
    assert scene.clearance(ARM, strip.configs[k], tau[k]) <= 0  # blocked by prediction
    assert scene.clearance(ARM, strip.configs[k]) > 0  # but clear now


# ---------------------------------------------------------------------------------------- params
def test_unknown_override_lists_valid_names() -> None:
    with pytest.raises(UnknownOptionError, match="repulsion_gain"):
        ElasticStrip(ARM, _line(5), repulsion_gian=1.0)


def test_overrides_replace_params_fields() -> None:
    strip = ElasticStrip(ARM, _line(5), StripParams(sweeps=7), max_step=0.01)
    assert strip.params.sweeps == 7 and strip.params.max_step == 0.01


def test_trajectory_longer_than_max_nodes_is_rejected() -> None:
    with pytest.raises(InputError, match="max_nodes"):
        ElasticStrip(ARM, _line(20), max_nodes=10)


# ---------------------------------------------------------------------------------------- basics
def test_times_follow_joint_speed_limit_and_clearance_is_at_node_times() -> None:
    scene = Scene([Circle((-14.0, 4.0), 1.0, velocity=(0.5, 0.5))])
    strip = ElasticStrip(ARM, _line(12), max_joint_speed=0.5, prediction_horizon=np.inf)
    status = strip.update(scene, PARK, 0.01)
    assert status.ok and status.reason is None and status.nodes == len(strip.configs)
    steps = np.max(np.abs(np.diff(strip.configs, axis=0)), axis=1)
    np.testing.assert_allclose(np.diff(strip.times), steps / 0.5)
    assert strip.times[0] == 0.0
    np.testing.assert_allclose(
        strip.clearance, scene.clearance(ARM, strip.configs, strip.times), rtol=1e-12
    )
    assert status.min_clearance == pytest.approx(strip.clearance.min())


def test_recorder_views_have_node_shapes() -> None:
    scene = Scene([Circle(MID_EE + 2.0 * OUT, 1.2)])
    strip = ElasticStrip(ARM, _line(15))
    strip.update(scene, PARK, 0.01)
    n_nodes = len(strip.configs)
    for arr in (strip.forces, strip.external_forces, strip.references):
        assert arr.shape == (n_nodes, 2)
    assert strip.bubbles.shape == strip.clearance.shape == strip.times.shape == (n_nodes,)
    assert np.all(strip.bubbles <= strip.clearance)
    assert np.all(strip.forces[[0, -1]] == 0)
    points, vectors = strip.workspace_forces()
    assert points.shape == vectors.shape and points.shape[1] == 2 and len(points) > 0
    assert np.all(np.linalg.norm(vectors, axis=1) > 0)


def test_attach_drops_passed_nodes_and_makes_q_now_node_zero() -> None:
    scene = Scene([Circle((-14.5, 9.0), 1.0)])
    traj = _line(10)
    strip = ElasticStrip(ARM, traj, sweeps=0, bubble_overlap=1e-9)
    q_now = traj.configs[3] + 0.25 * (traj.configs[4] - traj.configs[3])
    status = strip.update(scene, q_now, 0.1)
    assert status.ok
    np.testing.assert_array_equal(strip.configs[0], q_now)
    np.testing.assert_allclose(strip.configs[1:], traj.configs[4:])


# ---------------------------------------------------------------------------------- the invariant
def _crossing_circles(seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Circles moving tangentially at 12.5-16.5 from the base, across the distal link's sweep."""
    rng = np.random.default_rng(seed)
    m = 2 + seed % 2
    mid_angle = np.arctan2(OUT[1], OUT[0])
    r = rng.uniform(12.5, 16.5, m)
    a0 = mid_angle + rng.choice([-1, 1], m) * rng.uniform(0.9, 1.3, m)
    start = np.c_[r * np.cos(a0), r * np.sin(a0)]
    tangent = np.sign(mid_angle - a0)[:, None] * np.c_[-np.sin(a0), np.cos(a0)]
    return start, tangent * rng.uniform(1.5, 3.0, (m, 1)), rng.uniform(0.8, 1.5, m)


def _aimed_circles(seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Circles thrown at the strip's middle from outside: they cross the arm, breaks expected."""
    rng = np.random.default_rng(seed)
    m = 2 + seed % 2
    ang = np.arctan2(OUT[1], OUT[0]) + rng.uniform(-1.2, 1.2, m)
    start = MID_EE + 9.0 * np.c_[np.cos(ang), np.sin(ang)]
    aim = MID_EE + rng.normal(0.0, 1.5, (m, 2))
    return start, (aim - start) / rng.uniform(2.0, 4.0, (m, 1)), rng.uniform(0.8, 1.5, m)


def _run_invariant(circles: tuple[np.ndarray, np.ndarray, np.ndarray], ticks: int = 70) -> int:
    """Follow the strip while the circles move; check the invariant at every ok tick."""
    speed, dt = 0.25, 0.05
    strip = ElasticStrip(ARM, _line(20), max_joint_speed=speed)
    start, vel, radii = circles
    q = PARK.copy()
    ok_ticks = 0
    for k in range(ticks):
        scene = Scene(
            Circle(c + v * k * dt, r, v) for c, v, r in zip(start, vel, radii, strict=True)
        )
        status = strip.update(scene, q, dt)
        assert status.reason in (None, *STATUS_REASONS)
        assert status.ok == (status.reason is None)
        if status.ok:
            ok_ticks += 1
            _assert_invariant(strip, scene, q)
            q = _follow(strip, q, dt, speed)
        elif status.reason == BLOCKED_AHEAD:
            _assert_prefix_certified(strip, scene, q)
    return ok_ticks


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_invariant_holds_while_circles_slide_across_the_strip(seed: int) -> None:
    start, vel, radii = circles = _crossing_circles(seed)
    # The undeformed straight strip would be hit at its nodes' times at some tick.
    straight = _line(20).configs
    t = np.max(np.abs(np.diff(straight, axis=0)), axis=1).cumsum() / 0.25
    t = np.concatenate(([0.0], t))
    worst = min(
        Scene(Circle(c + v * k * 0.05, r, v) for c, v, r in zip(start, vel, radii, strict=True))
        .clearance(ARM, straight, t)
        .min()
        for k in range(70)
    )
    assert worst < 0
    assert _run_invariant(circles) >= 60


@pytest.mark.parametrize("seed", [4, 10])
def test_invariant_holds_while_circles_are_thrown_at_the_strip(seed: int) -> None:
    assert _run_invariant(_aimed_circles(seed)) >= 20


def test_invariant_with_a_moving_polygon() -> None:
    speed, dt = 0.25, 0.05
    strip = ElasticStrip(ARM, _line(20), max_joint_speed=speed)
    square = np.array([(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)])
    q = PARK.copy()
    for k in range(50):
        scene = Scene([Polygon(square + MID_EE + (6.0 - 3.0 * k * dt, 0.0), (-3.0, 0.0))])
        if strip.update(scene, q, dt).ok:
            _assert_invariant(strip, scene, q)
            q = _follow(strip, q, dt, speed)


# --------------------------------------------------------------------------------- deformation
def test_strip_deforms_away_from_an_obstacle_moving_onto_it() -> None:
    def run(sweeps: int) -> tuple[list[float], ElasticStrip]:
        strip = ElasticStrip(ARM, _line(20), sweeps=sweeps, predict=False)
        seen = []
        for k in range(60):
            center = MID_EE + (6.0 - min(k, 30) * 0.15) * OUT  # slides in to 1.5 from the arc
            strip.update(Scene([Circle(center, 1.0)]), PARK, 0.05)
            seen.append(float(strip.clearance[1:-1].min()))
        return seen, strip

    moving, strip = run(3)
    frozen, _ = run(0)
    assert frozen[-1] < 0.6  # left alone, the straight strip nearly touches the obstacle
    assert moving[-1] > frozen[-1] + 0.5
    assert moving[-1] > strip.params.safety_margin
    assert strip.status.ok


# ---------------------------------------------------------------------------------------- breaks
def test_goal_covered_breaks_the_strip() -> None:
    scene = Scene([Circle(ARM.end_effector(GOAL), 1.0)])
    strip = ElasticStrip(ARM, _line(10))
    status = strip.update(scene, PARK, 0.01)
    n_nodes = len(strip.configs)
    assert status == StripStatus(False, BROKEN_GOAL, n_nodes - 1, status.min_clearance, n_nodes)
    assert status.min_clearance <= 0


def test_goal_covered_later_by_a_moving_obstacle_breaks_with_prediction() -> None:
    # The obstacle is clear of the goal now but covers it at the goal's time stamp.
    strip = ElasticStrip(ARM, _line(10), max_joint_speed=1.0)
    status = strip.update(Scene([Circle((-100.0, -100.0), 1.0)]), PARK, 0.01)
    t_goal = float(strip.times[-1])
    goal_ee = ARM.end_effector(GOAL)
    scene = Scene([Circle(goal_ee + np.array([4.0 * t_goal, 0.0]), 1.0, velocity=(-4.0, 0.0))])
    assert scene.clearance(ARM, GOAL) > 0
    status = strip.update(scene, PARK, 0.01)
    assert status.reason == BROKEN_GOAL


def test_status_reasons_are_the_broken_ones_and_blocked_ahead() -> None:
    assert set(STATUS_REASONS) == {*BROKEN_REASONS, BLOCKED_AHEAD}
    assert not StripStatus(False, BLOCKED_AHEAD, 3, 0.1, 9).broken
    assert all(StripStatus(False, r, 0, 0.0, 2).broken for r in BROKEN_REASONS)


def test_nan_clearance_counts_as_collision() -> None:
    """A kernel double reporting nan: at the goal the strip breaks there, in the middle it breaks
    at a node in collision, at q_now it cannot attach; never ok, the prefix stops before it."""
    far = [Circle((40.0, 0.0), 1.0)]
    assert ElasticStrip(ARM, _line(10)).update(Scene(far), PARK, 0.01).ok

    def at_goal(q: np.ndarray) -> np.ndarray:
        return np.isclose(q, GOAL).all(-1)

    def middle(q: np.ndarray) -> np.ndarray:
        return (q[..., 1] > 0.55 * np.pi / 2) & (q[..., 1] < 0.7 * np.pi / 2)

    def at_park(q: np.ndarray) -> np.ndarray:
        return np.isclose(q, PARK).all(-1)

    for where, reason in (
        (at_goal, BROKEN_GOAL),
        (middle, BROKEN_COLLISION),
        (at_park, BROKEN_ATTACH),
    ):
        strip = ElasticStrip(ARM, _line(10))
        for _ in range(3):
            status = strip.update(NaNClearanceSceneDouble(far, where), PARK, 0.01)
            assert not status.ok and status.broken and status.reason == reason, where.__name__
            k = strip.certified_nodes
            assert not where(strip.configs[:k]).any()


def test_current_configuration_in_collision_cannot_be_attached() -> None:
    scene = Scene([Circle(ARM.end_effector(PARK) + np.array([0.5, 0.0]), 1.0)])
    strip = ElasticStrip(ARM, _line(10))
    status = strip.update(scene, PARK, 0.01)
    assert not status.ok and status.reason == BROKEN_ATTACH and status.node == 0


def test_gap_that_exceeds_node_cap_breaks_the_strip() -> None:
    near = PARK + 1e-3
    traj = Trajectory(np.vstack((PARK, near, GOAL)))
    scene = Scene([Circle(MID_EE + 2.5 * OUT, 1.0)])
    strip = ElasticStrip(ARM, traj, max_nodes=4, sweeps=0)
    status = strip.update(scene, PARK, 0.01)
    assert status.reason == BROKEN_GAP and status.node > 0 and status.nodes <= 4


def test_squeezed_strip_reports_no_convergence() -> None:
    strip = ElasticStrip(ARM, _line(20), sweeps=0, stall_updates=3, safety_margin=1.0)
    statuses = []
    for k in range(8):
        center = MID_EE + (2.5 - 0.1 * k) * OUT  # creeping toward the strip, inside the margin
        statuses.append(strip.update(Scene([Circle(center, 1.0)]), PARK, 0.01))
    assert statuses[0].ok
    assert statuses[-1].reason == BROKEN_CONVERGENCE


# ----------------------------------------------------------------------------- insert / remove
def test_nodes_are_inserted_where_neighbours_are_far() -> None:
    scene = Scene([Circle(MID_EE + 2.0 * OUT, 1.0)])
    strip = ElasticStrip(ARM, _line(2), sweeps=0)
    assert not certify_path(ARM, scene, strip.configs, None, max_depth=0).ok
    status = strip.update(scene, PARK, 0.01)
    assert status.ok and len(strip.configs) > 2
    _assert_invariant(strip, scene, PARK)
    # Inserted nodes are midpoints: they lie on the straight segment.
    dq = strip.configs - PARK
    cross = dq[:, 0] * (GOAL - PARK)[1] - dq[:, 1] * (GOAL - PARK)[0]
    np.testing.assert_allclose(cross, 0.0, atol=1e-12)


def test_removal_keeps_the_strip_short() -> None:
    scene = Scene([Circle((-14.5, 9.0), 1.0)])
    strip = ElasticStrip(ARM, _line(120))
    sizes = []
    for _ in range(4):
        status = strip.update(scene, PARK, 0.01)
        assert status.ok
        sizes.append(len(strip.configs))
        _assert_invariant(strip, scene, PARK)
    assert sizes[-1] < 20 and sizes == sorted(sizes, reverse=True)


# ----------------------------------------------------------------------- the prediction horizon
def _goal_crossed_at(t_cross: float) -> Scene:
    """A disc clear of the arm now that covers the goal's tip at ``t_cross`` s (4 units/s)."""
    goal_ee = ARM.end_effector(GOAL)
    return Scene([Circle(goal_ee + np.array([4.0 * t_cross, 0.0]), 1.0, velocity=(-4.0, 0.0))])


def test_nodes_are_checked_at_their_times_clamped_to_the_horizon() -> None:
    scene = Scene([Circle((-14.0, 4.0), 1.0, velocity=(0.5, 0.5))])
    strip = ElasticStrip(ARM, _line(12), max_joint_speed=0.5, prediction_horizon=0.6)
    assert strip.update(scene, PARK, 0.01).ok
    assert strip.times[-1] > 1.0  # most nodes are beyond the horizon
    tau = np.minimum(strip.times, 0.6)
    np.testing.assert_array_equal(strip.prediction_times, tau)
    np.testing.assert_allclose(strip.clearance, scene.clearance(ARM, strip.configs, tau))
    _assert_invariant(strip, scene, PARK)


def test_goal_predicted_blocked_beyond_the_horizon_is_not_a_break() -> None:
    # Slow arm: the goal is reached after ~3.1 s; the disc crosses the goal at the horizon (1 s).
    strip = ElasticStrip(ARM, _line(10), max_joint_speed=0.25)
    scene = _goal_crossed_at(1.0)
    assert scene.clearance(ARM, _line(10).configs).min() > 0  # the whole strip is clear now
    status = strip.update(scene, PARK, 0.01)
    assert strip.times[-1] > 1.0
    assert status.reason == BLOCKED_AHEAD and not status.ok and not status.broken
    assert status.node == len(strip.configs) - 1  # the goal is the blocked node
    _assert_prefix_certified(strip, scene, PARK)
    # Unclamped, the old semantics: the goal's own time is when the disc has long passed it.
    far = ElasticStrip(ARM, _line(10), max_joint_speed=0.25, prediction_horizon=np.inf)
    assert far.update(scene, PARK, 0.01).ok


def test_goal_blocked_within_the_horizon_or_now_breaks() -> None:
    # Within the horizon: a fast arm reaches the goal in 0.785 s, when the disc covers it.
    fast = ElasticStrip(ARM, _line(10), max_joint_speed=1.0, prediction_horizon=1.0)
    assert fast.update(_goal_crossed_at(np.pi / 4), PARK, 0.01).reason == BROKEN_GOAL
    # Beyond the horizon but covered now (a static disc on the goal): broken, not blocked.
    slow = ElasticStrip(ARM, _line(10), max_joint_speed=0.25)
    status = slow.update(Scene([Circle(ARM.end_effector(GOAL), 1.0)]), PARK, 0.01)
    assert status.reason == BROKEN_GOAL and status.broken


def test_blocked_ahead_for_too_long_reports_no_convergence() -> None:
    strip = ElasticStrip(ARM, _line(10), max_joint_speed=0.25, blocked_timeout=0.1, sweeps=0)
    scene = _goal_crossed_at(1.0)  # the same forecast every tick: the block never clears
    reasons = [strip.update(scene, PARK, 0.04).reason for _ in range(4)]
    assert reasons == [BLOCKED_AHEAD, BLOCKED_AHEAD, BROKEN_CONVERGENCE, BROKEN_CONVERGENCE]
    assert strip.status.broken


# ------------------------------------------------------------------------------------ wobble
def _node_one_swings(strip: ElasticStrip, scene: Scene, ticks: int = 200) -> tuple[NDArray, int]:
    """Follow node 1 at 1 rad/s (100 Hz); per tick the turn (rad) of the direction q_now ->
    node 1, and how many ticks node 1 lay behind q_now (against the direction to the goal).

    Ticks where the robot reached node 1 (so the next node 1 is the node after a corner of the
    path) are not counted as turns.
    """
    arm, step = strip.arm, 0.01
    q, turns, behind, last = PARK.copy(), [], 0, None
    for _ in range(ticks):
        assert strip.update(scene, q, 0.01).ok
        if len(strip.configs) <= 2 or np.max(np.abs(q - GOAL)) < 0.02:
            break
        d = strip.configs[1] - q
        angle = float(np.arctan2(d[1], d[0]))
        if last is not None:
            turns.append(abs(np.angle(np.exp(1j * (angle - last)))))
        behind += float(d @ (GOAL - q)) < 0
        last = None if np.max(np.abs(d)) <= step else angle  # reached: a corner comes next
        q = _follow(strip, q, 0.01, 1.0)
        assert scene.clearance(arm, q) > 0
    return np.array(turns), behind


@pytest.mark.parametrize("gap", [0.1, 0.18, 0.3])
def test_node_one_does_not_wobble_near_an_obstacle_close_to_the_goal(gap: float) -> None:
    # A disc beside the forearm at the goal, `gap` from its capsule: the strip must come in to a
    # goal inside the safety margin. Node 1 (where the robot steers) must not swing tick to tick.
    arm = PlanarArm((10.0, 7.0), link_radius=0.1)
    elbow, tip = arm.fk(GOAL)[1:]
    normal = np.array([-(tip - elbow)[1], (tip - elbow)[0]]) / 7.0
    scene = Scene([Circle(0.5 * (elbow + tip) + (1.0 + gap + 0.1) * normal, 1.0)])
    assert scene.clearance(arm, GOAL) == pytest.approx(gap)
    strip = ElasticStrip(arm, Trajectory(np.stack((PARK, GOAL))).resample(np.radians(5)))
    turns, behind = _node_one_swings(strip, scene)
    assert len(turns) > 50
    assert behind == 0
    assert np.percentile(turns, 90) < 0.05 and turns.max() < 0.3


# ------------------------------------------------------------------------------ blocked growth
def test_a_strip_blocked_by_a_passing_obstacle_does_not_pile_up_nodes() -> None:
    """A disc sweeping across the middle of the strip toward the base, predicted into it for a
    while: the strip reports the block but does not split the blocked stretch again every tick
    (it used to grow to ``max_nodes`` = 200 here), and whenever ok it is certified (oracle)."""
    strip = ElasticStrip(ARM, _line(12), max_joint_speed=0.5)
    start, velocity = MID_EE + 6.0 * OUT, -3.0 * OUT
    counts, blocked = [], 0
    for tick in range(150):
        t = 0.02 * tick
        scene = Scene([Circle(start + t * velocity, 1.2, velocity=velocity)])
        status = strip.update(scene, PARK, 0.02)
        counts.append(len(strip.configs))
        blocked += status.reason == BLOCKED_AHEAD
        if status.ok:
            _assert_invariant(strip, scene, PARK)
        elif status.reason == BLOCKED_AHEAD:  # what the robot may follow is certified
            k = strip.certified_nodes
            tau = np.minimum(strip.times, strip.params.prediction_horizon)[:k]
            assert not path_collides(ARM, scene, strip.configs[:k], tau)
    assert blocked > 20  # the disc did block the strip for a while
    assert max(counts) <= 100
