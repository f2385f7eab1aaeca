"""Our RRT-Connect (elastic.planners.rrt) and the GlobalPlanner's sampling for more than 3 links:
paths
certified and checked by the independent oracle, seeded and deterministic, the typed error when
there is no path, limits kept."""

from __future__ import annotations

import numpy as np
import pytest

from elastic import jit
from elastic.errors import InputError, PlanningError
from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Circle, Scene
from elastic.planners.certify import certify_path
from elastic.planners.global_planner import GlobalPlanner
from elastic.planners.rrt import RRTConnect
from tests.limited_arm import limited_arm
from tests.oracle import path_collides

ARM5 = PlanarArm((5.0, 4.0, 4.0, 3.0, 2.0), link_radius=0.3)


def _blocked_query(arm: PlanarArm, seed: int):
    """Four discs around the base and a free start and goal whose straight line collides."""
    rng = np.random.default_rng(seed)
    reach = float(arm.lengths.sum())
    while True:
        ang, dist = rng.uniform(0, 2 * np.pi, 4), rng.uniform(0.35, 0.9, 4) * reach
        scene = Scene(
            Circle(d * np.array([np.cos(a), np.sin(a)]), 0.1 * reach)
            for a, d in zip(ang, dist, strict=True)
        )
        q = rng.uniform(-np.pi, np.pi, (2, arm.n))
        if np.all(scene.clearance(arm, q) > 0) and path_collides(arm, scene, q):
            return scene, q[0], q[1]


@pytest.mark.parametrize("lengths", [(6.0, 5.0, 4.0, 3.0), (5.0, 4.0, 4.0, 3.0, 2.0)])
@pytest.mark.parametrize("seed", range(3))
def test_sampling_paths_are_certified_and_oracle_free(lengths: tuple, seed: int) -> None:
    arm = PlanarArm(lengths, link_radius=0.3)
    scene, start, goal = _blocked_query(arm, seed)
    planner = GlobalPlanner(arm, 5.0)  # auto: the straight line collides, so it samples
    try:
        traj = planner.plan(start, goal, scene)
    except PlanningError as exc:
        assert "RRT-Connect found no certified path" in str(exc)
        return
    q = traj.configs
    np.testing.assert_array_equal(q[[0, -1]], [start, goal])
    assert traj.max_step <= np.radians(5.0) + 1e-12
    assert certify_path(arm, scene, q).ok
    assert not path_collides(arm, scene, q)


def test_most_blocked_queries_are_solved() -> None:
    solved = 0
    for seed in range(3):
        scene, start, goal = _blocked_query(ARM5, seed)
        try:
            GlobalPlanner(ARM5, 5.0).plan(start, goal, scene)
            solved += 1
        except PlanningError:
            pass
    assert solved >= 2


def test_seeded_and_deterministic() -> None:
    scene, start, goal = _blocked_query(ARM5, 1)
    a = RRTConnect(ARM5, 5.0, seed=3).plan(start, goal, scene)
    b = RRTConnect(ARM5, 5.0, seed=3).plan(start, goal, scene)
    np.testing.assert_array_equal(a, b)
    c = RRTConnect(ARM5, 5.0, seed=4).plan(start, goal, scene)
    assert not (a.shape == c.shape and np.array_equal(a, c))


def test_no_path_is_a_planning_error() -> None:
    # Joint 1 limited to [-0.3, 0.3]: the disc in link 1's way cannot be folded around.
    arm = limited_arm((6.0, 4.0, 3.0, 2.0), [None, (-0.3, 0.3), None, None])
    scene = Scene([Circle(8.5 * np.array([np.cos(1.0), np.sin(1.0)]), 1.0)])
    start, goal = np.zeros(4), np.array([2.0, 0.0, 0.0, 0.0])
    with pytest.raises(PlanningError, match="RRT-Connect found no certified path in 300"):
        GlobalPlanner(arm, 5.0, "sampling", max_rounds=300).plan(start, goal, scene)
    free = PlanarArm((6.0, 4.0, 3.0, 2.0))
    traj = GlobalPlanner(free, 5.0, "sampling").plan(start, goal, scene)
    assert np.max(np.abs(traj.configs[:, 1])) > 0.3
    assert not path_collides(free, scene, traj.configs)


def test_limited_joints_are_sampled_in_their_interval() -> None:
    limits = [(-1.0, 1.5), None, (-2.0, 0.5), None, (0.0, 2.0)]
    arm = limited_arm(ARM5.lengths, limits, link_radius=0.3)
    scene = Scene([Circle((9.0, 6.0), 2.0), Circle((-4.0, 10.0), 2.0)])
    start = np.array([-0.9, 0.5, -1.9, 0.2, 0.1])
    goal = np.array([1.4, -0.5, 0.4, -0.2, 1.9])
    for seed in range(3):
        q = GlobalPlanner(arm, 5.0, "sampling", seed=seed).plan(start, goal, scene).configs
        for k, lim in enumerate(limits):
            if lim is not None:
                assert np.all(q[:, k] >= lim[0]) and np.all(q[:, k] <= lim[1])
        assert not path_collides(arm, scene, q)


def test_bad_options() -> None:
    for kw in ({"seed": -1}, {"seed": 1.5}, {"max_rounds": 0}, {"max_rounds": True}):
        with pytest.raises(InputError):
            GlobalPlanner(ARM5, 5.0, "sampling", **kw)


def test_a_long_connect_is_certified_in_its_own_pieces() -> None:
    # A connect certified piece by piece (each at most the resolution) was stored as one long
    # edge, which certify_path could not re-certify within its depth: the plan failed as
    # "internal". The path now keeps the pieces' cuts.
    from sim.bench.global_n.measure import DEFAULT_ARMS, queries

    arm = DEFAULT_ARMS["5link"]
    scene, start, goal = queries(arm, 2)[1]
    rows = RRTConnect(arm, 5.0, seed=1).plan(start, goal, scene)
    assert certify_path(arm, scene, rows).ok and not path_collides(arm, scene, rows)


@pytest.mark.skipif(not jit.available(), reason="numba (the fast extra) is not installed")
def test_compiled_and_reference_checks_make_the_same_plans() -> None:
    for seed in range(3):
        scene, start, goal = _blocked_query(ARM5, seed)
        try:
            rows = RRTConnect(ARM5, 5.0, seed=seed).plan(start, goal, scene)
        except PlanningError:
            with jit.reference_only(), pytest.raises(PlanningError, match="no certified path"):
                RRTConnect(ARM5, 5.0, seed=seed).plan(start, goal, scene)
            continue
        with jit.reference_only():
            ref = RRTConnect(ARM5, 5.0, seed=seed).plan(start, goal, scene)
        np.testing.assert_allclose(rows, ref, rtol=0, atol=1e-12)
