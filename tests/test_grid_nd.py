"""The n-link grid search (elastic.planners.grid_nd) against a brute-force search of the same grid,
and the
GlobalPlanner's grid method for 1 and 3 links, its paths checked by the independent oracle."""

from __future__ import annotations

import contextlib
import itertools
from collections import deque

import numpy as np
import pytest

from elastic import jit
from elastic.errors import InputError, PlanningError
from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Circle, Polygon, Scene
from elastic.planners import grid_nd_astar
from elastic.planners.certify import certify_path
from elastic.planners.global_planner import GlobalPlanner
from elastic.planners.grid_nd import grid_search_nd, offsets, window
from elastic.planners.grid_search import EDGE_DEPTH
from tests.limited_arm import limited_arm
from tests.oracle import path_collides

ARM3 = PlanarArm((6.0, 4.0, 3.0), link_radius=0.2)


def _brute_force_reachable(arm, scene, start, goal, n_cells, margin=0.0) -> bool:
    """Breadth-first search of the grid graph built edge by edge with ``certify_path``: window
    vertices, every edge between neighbours (each joint -h, 0 or +h) certified at depth
    ``EDGE_DEPTH``, start and goal joined to the 4^n blocks around them and to each other."""
    win = window(arm, start, [goal], n_cells)
    h = win.step

    def free(qa, qb) -> bool:
        return certify_path(arm, scene, [qa, qb], margin=margin, max_depth=EDGE_DEPTH).ok

    if free(start, goal):
        return True
    shape = np.array(win.shape)

    def block(q):
        base = np.floor(q / h).astype(int) - 1 - win.first
        for off in itertools.product(range(4), repeat=arm.n):
            u = base + np.array(off)
            if np.all((u >= 0) & (u < shape)):
                yield tuple(u)

    def config(u):
        return (np.array(u) + win.first) * h

    targets = {u for u in block(goal) if free(config(u), goal)}
    queue = deque(u for u in block(start) if free(start, config(u)))
    seen = set(queue)
    steps = [np.array(d) for d in itertools.product((-1, 0, 1), repeat=arm.n) if any(d)]
    while queue:
        u = queue.popleft()
        if u in targets:
            return True
        for d in steps:
            v = tuple(np.array(u) + d)
            if v in seen or not np.all((np.array(v) >= 0) & (np.array(v) < shape)):
                continue
            if free(config(u), config(v)):
                seen.add(v)
                queue.append(v)
    return False


def _query(rng: np.random.Generator, arm: PlanarArm, scene: Scene):
    while True:
        q = rng.uniform(-np.pi, np.pi, (2, arm.n))
        if np.all(scene.clearance(arm, q) > 0):
            return q[0], q[1]


def test_offsets_are_each_undirected_edge_once() -> None:
    for n in (1, 2, 3):
        fwd = offsets(n)
        both = np.concatenate((fwd, -fwd))
        assert len(fwd) == (3**n - 1) // 2
        assert len({tuple(d) for d in both}) == 3**n - 1


@pytest.mark.parametrize("kernels", ["compiled", "numpy"])
@pytest.mark.parametrize("seed", range(6))
def test_finds_a_path_exactly_when_brute_force_does(seed: int, kernels: str) -> None:
    rng = np.random.default_rng(seed)
    scene = Scene([Circle(rng.uniform(-9, 9, 2), rng.uniform(1.0, 2.5)) for _ in range(4)])
    start, goal = _query(rng, ARM3, scene)
    res = 45.0
    expected = _brute_force_reachable(ARM3, scene, start, goal, 8)
    planner = GlobalPlanner(ARM3, res, "grid")
    with jit.reference_only() if kernels == "numpy" else contextlib.nullcontext():
        if expected:
            traj = planner.plan(start, goal, scene)
            np.testing.assert_array_equal(traj.configs[[0, -1]], [start, goal])
            assert certify_path(ARM3, scene, traj.configs).ok
            assert not path_collides(ARM3, scene, traj.configs)
        else:
            with pytest.raises(PlanningError, match="no path"):
                planner.plan(start, goal, scene)


def test_both_outcomes_occur_among_the_brute_force_cases() -> None:
    found = set()
    for seed in range(6):
        rng = np.random.default_rng(seed)
        scene = Scene([Circle(rng.uniform(-9, 9, 2), rng.uniform(1.0, 2.5)) for _ in range(4)])
        start, goal = _query(rng, ARM3, scene)
        try:
            GlobalPlanner(ARM3, 45.0, "grid").plan(start, goal, scene)
            found.add(True)
        except PlanningError:
            found.add(False)
    assert found == {True, False}


def test_three_links_at_5_deg_go_around_an_obstacle() -> None:
    arm = PlanarArm((8.0, 6.0, 4.0), link_radius=0.3)
    scene = Scene([Circle((0.0, 12.0), 2.0), Circle((-9.0, -6.0), 1.5)])
    start, goal = np.array([0.3, 0.3, 0.3]), np.array([2.8, 0.3, 0.3])
    assert path_collides(arm, scene, [start, goal])
    planner = GlobalPlanner(arm, 5.0, "grid")
    traj = planner.plan(start, goal, scene)
    np.testing.assert_array_equal(traj.configs[[0, -1]], [start, goal])
    assert traj.max_step <= np.radians(5.0) + 1e-12
    assert not path_collides(arm, scene, traj.configs)


def test_one_link() -> None:
    arm = PlanarArm((9.0,))
    scene = Scene([Circle((0.0, 9.0), 1.0)])
    start, goal = np.array([0.0]), np.array([3.0])
    with pytest.raises(PlanningError, match="no path"):  # 3.0 as given is behind the disc
        GlobalPlanner(arm, 5.0, "grid").plan(start, goal, scene)
    traj = GlobalPlanner(arm, 5.0, "grid", wrap=True).plan(start, goal, scene)
    np.testing.assert_allclose(traj.configs[-1], goal - 2 * np.pi)  # the long way round
    assert not path_collides(arm, scene, traj.configs)


def test_a_limited_joint_is_an_interval_not_a_torus() -> None:
    # The disc stands in link 1's way as joint 0 turns from 0 to 2: unlimited, joint 1 folds
    # out of the way; limited to [-0.3, 0.3] it cannot, and there is no path.
    lengths = (6.0, 4.0, 3.0)
    scene = Scene([Circle(8.5 * np.array([np.cos(1.0), np.sin(1.0)]), 1.0)])
    start, goal = np.zeros(3), np.array([2.0, 0.0, 0.0])
    free_arm = PlanarArm(lengths)
    traj = GlobalPlanner(free_arm, 10.0, "grid").plan(start, goal, scene)
    assert np.max(np.abs(traj.configs[:, 1])) > 0.3
    assert not path_collides(free_arm, scene, traj.configs)
    arm = limited_arm(lengths, [None, (-0.3, 0.3), None])
    for res in (10.0, 30.0):
        with pytest.raises(PlanningError, match="no path"):
            GlobalPlanner(arm, res, "grid").plan(start, goal, scene)
    assert not _brute_force_reachable(arm, scene, start, goal, 12)
    assert _brute_force_reachable(free_arm, scene, start, goal, 12)


def test_limited_rows_stay_within_the_limits() -> None:
    arm = limited_arm((6.0, 4.0, 3.0), [(-1.0, 1.2), (-2.0, 2.0), None])
    scene = Scene([Circle((8.0, 4.0), 1.2), Circle((7.0, -4.0), 1.2)])
    start, goal = np.array([-0.9, 1.9, 0.0]), np.array([1.1, -1.9, 0.5])
    for method in ("grid", "auto", "sampling"):
        traj = GlobalPlanner(arm, 5.0, method).plan(start, goal, scene)
        q = traj.configs
        assert np.all(q[:, 0] >= -1.0) and np.all(q[:, 0] <= 1.2)
        assert np.all(q[:, 1] >= -2.0) and np.all(q[:, 1] <= 2.0)
        assert not path_collides(arm, scene, q)
    with pytest.raises(InputError, match="limits"):
        GlobalPlanner(arm, 5.0).plan(np.array([1.5, 0.0, 0.0]), goal, scene)


def _length(rows: np.ndarray) -> float:
    return float(np.sum(np.linalg.norm(np.diff(rows, axis=0), axis=1)))


@pytest.mark.skipif(not jit.available(), reason="numba (the fast extra) is not installed")
@pytest.mark.parametrize("res", [30.0, 15.0])
@pytest.mark.parametrize("seed", range(5))
def test_compiled_astar_agrees_with_the_numpy_reference(res: float, seed: int) -> None:
    # The same graph: a path exactly when the reference finds one, and A*'s is no longer than
    # the reference's breadth-first one (both raw, before shortcutting).
    rng = np.random.default_rng(seed)
    arm = limited_arm((6.0, 4.0, 3.0), [None, (-2.5, 2.5), None], link_radius=0.2)
    obs: list = [Circle(rng.uniform(-9, 9, 2), rng.uniform(1.0, 2.5)) for _ in range(3)]
    obs.append(Polygon([(7.0, -2.0), (9.0, -2.0), (9.0, 1.0), (7.0, 1.0)]))
    scene = Scene(obs)
    start, goal = _query(rng, arm, scene)
    start[1], goal[1] = np.clip([start[1], goal[1]], -2.4, 2.4)
    if not np.all(scene.clearance(arm, np.vstack((start, goal))) > 0):
        pytest.skip("the clipped query collides")
    assert grid_nd_astar.applies(arm, scene)
    try:
        with jit.reference_only():
            ref, _ = grid_search_nd(arm, scene, start, [goal], 0.0, res)
    except PlanningError:
        with pytest.raises(PlanningError, match="no path"):
            grid_nd_astar.astar_search(arm, scene, start, [goal], 0.0, res)
        return
    rows, _ = grid_nd_astar.astar_search(arm, scene, start, [goal], 0.0, res)
    np.testing.assert_array_equal(rows[[0, -1]], [start, goal])
    assert certify_path(arm, scene, rows).ok and certify_path(arm, scene, ref).ok
    assert _length(rows) <= _length(ref) + 1e-9
    assert not path_collides(arm, scene, rows)
