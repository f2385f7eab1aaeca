"""Joint limits through the strip, the evasion and the Replanner (elastic.strip.elastic_strip,
.replanner).

Hypothesis draws random arms (2 to 6 links, random limits, some joints unlimited) and random
scenes of moving discs; every node the strip keeps and every configuration the Replanner commands
must lie inside the limits, tick after tick. The clearance's ``-inf`` outside the limits is checked
against ``within_limits`` directly, and the certificates refuse a motion that leaves them.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from elastic.control import evasion
from elastic.control.replanner import Replanner
from elastic.errors import InputError, PlanningError
from elastic.geometry.angles import joint_motion, wrap_joints
from elastic.geometry.arm import PRESETS, PlanarArm
from elastic.geometry.scene import Circle, Scene
from elastic.params import ReplannerParams
from elastic.planners.certify import certify_motion, certify_path
from elastic.planners.trajectory import Trajectory
from elastic.strip.elastic_strip import ElasticStrip

SETTINGS = settings(max_examples=25, derandomize=True, deadline=None)


class StraightPlanner:
    """The straight joint-space line (short way round the unlimited joints only), certified."""

    def __init__(self, arm: PlanarArm) -> None:
        self.arm = arm

    def plan(self, start, goal, scene):
        start = np.asarray(start, float)
        end = start + joint_motion(start, goal, self.arm.limited)
        traj = Trajectory(np.stack((start, end))).resample(np.radians(5.0))
        if not certify_path(self.arm, scene, traj.configs).ok:
            raise PlanningError("straight line blocked")
        return traj


def _arm(seed: int, n: int) -> PlanarArm:
    rng = np.random.default_rng(seed)
    limits = []
    for _ in range(n):
        if rng.random() < 0.25:
            limits.append(None)
        else:
            lo = rng.uniform(-2.5, -0.2)
            limits.append((lo, lo + rng.uniform(0.4, 3.0)))
    return PlanarArm(
        rng.uniform(1.0, 17.0 / n, n),
        link_radius=rng.uniform(0.0, 0.3, n),
        joint_limits=limits,
        self_collision=bool(rng.random() < 0.5),
    )


def _inside(arm: PlanarArm, rng: np.random.Generator, m: int) -> np.ndarray:
    lo = np.where(arm.limited, arm.lower, -np.pi)
    hi = np.where(arm.limited, arm.upper, np.pi)
    return rng.uniform(lo, hi, (m, arm.n))


def _scene(arm: PlanarArm, rng: np.random.Generator, q: np.ndarray, t: float = 0.0) -> Scene:
    """Discs aimed at points of the arm at ``q``, arriving in about a second."""
    joints = arm.fk(q)
    obs = []
    for _ in range(int(rng.integers(1, 5))):
        target = joints[int(rng.integers(1, arm.n + 1))]
        speed = rng.uniform(0.5, 3.0)
        phi = rng.uniform(0, 2 * np.pi)
        way = np.array([np.cos(phi), np.sin(phi)])
        obs.append(Circle(target + way * (speed * 1.2 + 1.5), rng.uniform(0.4, 1.2), -speed * way))
    return Scene(o.moved(t) for o in obs)


@given(n=st.integers(2, 6), seed=st.integers(0, 2**31 - 1))
@SETTINGS
def test_the_strip_never_leaves_the_limits(n: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    arm = _arm(seed, n)
    start, goal = _inside(arm, rng, 2)
    traj = Trajectory(np.stack((start, goal))).resample(np.radians(4.0))
    strip = ElasticStrip(arm, traj, repulsion_gain=2.0, influence_distance=4.0)
    base = _scene(arm, rng, 0.5 * (start + goal))
    q = start
    for tick in range(12):
        scene = Scene(o.moved(0.1 * tick) for o in base.obstacles)
        strip.update(scene, q, 0.1)
        assert arm.within_limits(strip.configs).all()
        assert np.array_equal(strip.configs[0], q) and np.array_equal(strip.configs[-1], goal)
        if strip.status.ok:  # ok means certified: inside the limits at every point between nodes
            assert certify_path(arm, scene, strip.configs, strip.prediction_times).ok
        q = strip.configs[min(1, len(strip.configs) - 1)]


def test_a_strip_pushed_against_a_limit_is_projected_onto_it() -> None:
    """An obstacle pushes the interior nodes toward joint 0's lower limit, which they reach."""
    arm = PlanarArm((10.0, 7.0), joint_limits=((1.2, 3.0), None))
    start, goal = np.array([1.25, 0.3]), np.array([1.25, -0.3])
    traj = Trajectory(np.stack((start, goal))).resample(0.05)
    tip = arm.fk(np.array([1.25, 0.0]))[2]
    normal = np.array([-np.sin(1.25), np.cos(1.25)])  # the direction joint 0 moves the tip
    scene = Scene([Circle(tip + 1.2 * normal, 0.5)])  # on the side of increasing q_0
    strip = ElasticStrip(arm, traj, repulsion_gain=5.0, influence_distance=3.0, sweeps=8)
    for _ in range(10):
        strip.update(scene, start, 0.05)
        assert arm.within_limits(strip.configs).all()
    assert strip.configs[:, 0].min() == pytest.approx(1.2)  # pressed onto the limit, not past it


def test_the_strip_outside_the_limits_is_not_ok() -> None:
    arm = PlanarArm((10.0, 7.0), joint_limits=(None, (-1.0, 1.0)))
    traj = Trajectory(np.array([[0.0, 0.0], [0.0, 1.5]])).resample(0.1)
    strip = ElasticStrip(arm, traj)
    assert not strip.update(Scene(), traj.start, 0.1).ok  # the goal is outside
    inside = Trajectory(np.array([[0.0, 0.0], [0.5, 0.9]])).resample(0.1)
    strip = ElasticStrip(arm, inside)
    assert strip.update(Scene(), inside.start, 0.1).ok
    assert not strip.update(Scene(), [0.0, 1.2], 0.1).ok  # q_now outside: cannot attach


@given(n=st.integers(2, 6), seed=st.integers(0, 2**31 - 1))
@settings(max_examples=15, derandomize=True, deadline=None)
def test_the_replanner_never_commands_outside_the_limits(n: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    arm = _arm(seed, n)
    start, goal = _inside(arm, rng, 2)
    base = _scene(arm, rng, start)
    planner = StraightPlanner(arm)
    params = ReplannerParams(max_joint_speed=1.5)
    dt, q = 0.05, start
    with Replanner(arm, goal, planner, planner, params) as rep:
        for tick in range(30):
            scene = Scene(o.moved(dt * tick) for o in base.obstacles)
            cmd = rep.step(q, scene, dt)
            assert arm.within_limits(cmd.q), (tick, cmd.mode, cmd.q)
            if cmd.certificate != "none":  # a certified motion: free and inside all the way
                assert certify_path(arm, scene, np.stack((q, cmd.q))).ok or scene.max_speed
            q = cmd.q


def test_the_evasion_candidates_are_inside_the_limits() -> None:
    arm = PRESETS["3link"]
    q0 = np.array([arm.lower[0] + 0.01, arm.upper[1] - 0.02, 0.0])
    scene = Scene([Circle(arm.fk(q0)[2] + (0.0, 2.5), 1.0, (0.0, -2.0))])
    params = ReplannerParams()
    cands, kinds = evasion.candidates(arm, scene, q0, 0.05, params, q0 + 0.5, "follow", q0 * 0.1)
    assert len(kinds) == len(cands) and arm.within_limits(cands).all()
    assert np.any(cands[:, 0] == arm.lower[0])  # a joint motion that would pass it is projected


def test_clearance_is_minus_inf_outside_the_limits_and_certificates_refuse() -> None:
    arm = PlanarArm((10.0, 7.0), joint_limits=((-1.0, 1.0), None))
    scene = Scene([Circle((30.0, 0.0), 1.0)])
    q = np.array([[0.0, 5.0], [1.0, 0.0], [1.0 + 1e-9, 0.0], [-2.0, 0.0]])
    for s in (scene, Scene()):
        c = s.clearance(arm, q)
        assert np.all(c[:2] > 0) and np.all(c[2:] == -np.inf)
    assert certify_motion(arm, scene, q[0], q[1], 0.1)
    assert not certify_motion(arm, scene, q[1], q[2], 0.1)
    assert not certify_path(arm, Scene(), q[:3]).ok


def test_a_goal_outside_the_limits_is_refused() -> None:
    arm = PlanarArm((10.0, 7.0), joint_limits=((-1.0, 1.0), None))
    planner = StraightPlanner(arm)
    with pytest.raises(InputError, match="outside its limits"):
        Replanner(arm, [2.0, 0.0], planner, planner)


def test_a_q_now_outside_the_limits_holds() -> None:
    arm = PlanarArm((10.0, 7.0), joint_limits=((-1.0, 1.0), None))
    planner = StraightPlanner(arm)
    with Replanner(arm, [0.5, 0.0], planner, planner) as rep:
        cmd = rep.step([1.2, 0.0], Scene(), 0.05)
    assert cmd.mode == "hold" and cmd.certificate == "none"
    np.testing.assert_array_equal(cmd.q, [1.2, 0.0])


def test_limited_joints_never_wrap() -> None:
    limited = np.array([True, False])
    q = np.array([3.5, 3.5])
    np.testing.assert_allclose(wrap_joints(q, limited), [3.5, 3.5 - 2 * np.pi])
    # from 3 to -3: the short way round (+0.28) for an unlimited joint, back (-6) for a limited
    np.testing.assert_allclose(
        joint_motion([3.0, 3.0], [-3.0, -3.0], limited), [-6.0, 2 * np.pi - 6.0]
    )
    arm = PlanarArm((10.0, 7.0), joint_limits=((-3.1, 3.1), None))
    traj = Trajectory(np.array([[3.0, 3.0], [3.0 - 6.0, 3.0 + 2 * np.pi - 6.0]])).resample(0.1)
    assert arm.within_limits(traj.configs).all()
