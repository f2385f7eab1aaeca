"""The grid search (elastic.planners.grid_search, the graph of elastic.planners.grid_graph) against
brute-force searches of the same grid (breadth first for reachability, scipy's Dijkstra for the
shortest length), and the GlobalPlanner's grid method for 1 and 3 links, its paths checked by the
independent oracle."""

from __future__ import annotations

import contextlib
import itertools
from collections import deque

import numpy as np
import pytest

from elastic import jit
from elastic.errors import InputError, PlanningError
from elastic.geometry.arm import PRESETS, PlanarArm
from elastic.geometry.scene import Circle, Polygon, Scene
from elastic.planners import grid_astar
from elastic.planners.certify import certify_path
from elastic.planners.cspace_chain import chain_clearance
from elastic.planners.global_planner import GlobalPlanner
from elastic.planners.grid_graph import offsets, window
from elastic.planners.grid_search import reference_search
from elastic.planners.segments import EDGE_DEPTH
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
    # the 2-link grid's neighbour order (its ties, hence its plans, as before the merge)
    np.testing.assert_array_equal(offsets(2), [(0, 1), (1, 0), (1, 1), (1, -1)])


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


def test_negative_elbow_angles_of_a_limited_self_colliding_arm_are_on_the_grid() -> None:
    """The self-distance grid is geometry (a torus angle past pi is a negative joint value): with
    limits and self-collision together the 3link preset once saw every negative elbow angle as
    outside its limits, and the grid solved none of the benchmark's 3link queries."""
    arm = PRESETS["3link"]
    n_cells = 24  # 15 degrees
    grid = chain_clearance(arm, Scene([]), n_cells)  # the self-distance alone
    h = 2 * np.pi / n_cells
    rng = np.random.default_rng(2)
    for idx in rng.integers(0, n_cells, (30, 3)):
        q = (idx * h + np.pi) % (2 * np.pi) - np.pi  # the same angles in (-pi, pi]
        if not arm.within_limits(q):
            continue
        want = float(Scene([]).clearance(arm, q))  # the limited arm, inside its limits
        assert grid[tuple(idx)] == pytest.approx(want, abs=1e-9)
    far = Scene([Circle((40.0, 0.0), 1.0)])
    start, goal = np.array([0.3, -1.2, -0.9]), np.array([1.4, -0.4, -1.6])
    traj = GlobalPlanner(arm, 10.0, "grid").plan(start, goal, far)
    q = traj.configs
    assert np.all(arm.within_limits(q)) and not path_collides(arm, far, q)
    assert float(Scene([]).clearance(arm, q).min()) > 0  # never folded onto itself


def _length(rows: np.ndarray) -> float:
    return float(np.sum(np.linalg.norm(np.diff(rows, axis=0), axis=1)))


@pytest.mark.skipif(not jit.available(), reason="numba (the fast extra) is not installed")
@pytest.mark.parametrize("res", [30.0, 15.0])
@pytest.mark.parametrize("seed", range(5))
def test_compiled_astar_agrees_with_the_numpy_reference(res: float, seed: int) -> None:
    # The same graph: a path exactly when the reference finds one, and of the same (shortest)
    # length (both raw, before shortcutting).
    rng = np.random.default_rng(seed)
    arm = limited_arm((6.0, 4.0, 3.0), [None, (-2.5, 2.5), None], link_radius=0.2)
    obs: list = [Circle(rng.uniform(-9, 9, 2), rng.uniform(1.0, 2.5)) for _ in range(3)]
    obs.append(Polygon([(7.0, -2.0), (9.0, -2.0), (9.0, 1.0), (7.0, 1.0)]))
    scene = Scene(obs)
    start, goal = _query(rng, arm, scene)
    start[1], goal[1] = np.clip([start[1], goal[1]], -2.4, 2.4)
    if not np.all(scene.clearance(arm, np.vstack((start, goal))) > 0):
        pytest.skip("the clipped query collides")
    assert grid_astar.applies(arm, scene)
    try:
        with jit.reference_only():
            ref, _ = reference_search(arm, scene, start, [goal], 0.0, res)
    except PlanningError:
        with pytest.raises(PlanningError, match="no path"):
            grid_astar.astar_search(arm, scene, start, [goal], 0.0, res)
        return
    rows, _ = grid_astar.astar_search(arm, scene, start, [goal], 0.0, res)
    np.testing.assert_array_equal(rows[[0, -1]], [start, goal])
    assert certify_path(arm, scene, rows).ok and certify_path(arm, scene, ref).ok
    assert _length(rows) == pytest.approx(_length(ref), rel=1e-9)
    assert not path_collides(arm, scene, rows)


def _brute_force_shortest(arm, scene, start, goal, res, margin=0.0) -> float:
    """The shortest start-goal length in the grid graph built edge by edge: window vertices,
    every edge between neighbours certified by ``certify_path`` at depth ``EDGE_DEPTH`` from the
    lower end's torus configuration, weighted by its joint-space length, start and goal joined
    to the 4^n blocks around them and to each other; scipy's Dijkstra (inf: no path)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra

    n_cells = round(360.0 / res)
    win = window(arm, start, [goal], n_cells)
    h, size = win.step, win.size

    def free(qa, qb) -> bool:
        return certify_path(arm, scene, [qa, qb], margin=margin, max_depth=EDGE_DEPTH).ok

    rows, cols, lens = [size], [size + 1], [float(np.linalg.norm(goal - start))]
    if not free(start, goal):
        rows, cols, lens = [], [], []
    shape = np.array(win.shape)
    for d in itertools.product((-1, 0, 1), repeat=arm.n):
        if not any(d) or next(x for x in d if x) < 0:
            continue
        for u in itertools.product(*(range(w) for w in win.shape)):
            v = np.array(u) + d
            if np.all((v >= 0) & (v < shape)):
                qa = np.mod(np.array(u) + win.first, n_cells) * h
                if free(qa, qa + np.array(d) * h):
                    rows.append(int(np.ravel_multi_index(u, win.shape)))
                    cols.append(int(np.ravel_multi_index(tuple(v), win.shape)))
                    lens.append(float(np.linalg.norm(d)) * h)
    for node, q in ((size, start), (size + 1, goal)):
        for v in win.around(q):
            qv = win.configs(np.array([v]))[0]
            if free(q, qv):
                rows.append(node)
                cols.append(int(v))
                lens.append(float(np.linalg.norm(qv - q)))
    graph = coo_matrix((lens, (rows, cols)), shape=(size + 2, size + 2)).tocsr()
    return float(dijkstra(graph, directed=False, indices=size)[size + 1])


def _detour_cases() -> list[tuple[PlanarArm, Scene, np.ndarray, np.ndarray, float, float]]:
    """Queries whose straight line collides but the grid has a path (the paper's 1b; three links
    around a disc)."""
    from bezier.paper import ARM, GOAL, PARK, SCENARIOS

    arm3 = PlanarArm((8.0, 6.0, 4.0), link_radius=0.3)
    scene3 = Scene([Circle((0.0, 12.0), 2.0), Circle((-9.0, -6.0), 1.5)])
    park, goal = np.array(PARK), np.array(GOAL)
    return [
        (ARM, SCENARIOS["1b"], park, goal, 20.0, 0.0),
        (ARM, SCENARIOS["1b"], park, goal, 30.0, 0.1),
        (arm3, scene3, np.array([0.3, 0.3, 0.3]), np.array([2.8, 0.3, 0.3]), 60.0, 0.0),
    ]


@pytest.mark.parametrize("case", range(3), ids=["1b-20deg", "1b-30deg-margin", "3link-60deg"])
def test_the_path_is_as_short_as_brute_force_dijkstra(case: int) -> None:
    """The compiled and the numpy search return grid paths of the brute-force graph's shortest
    length (scipy's Dijkstra), longer than the colliding straight line."""
    arm, scene, start, goal, res, margin = _detour_cases()[case]
    assert path_collides(arm, scene, [start, goal])
    expected = _brute_force_shortest(arm, scene, start, goal, res, margin)
    assert np.isfinite(expected) and expected > np.linalg.norm(goal - start)
    with jit.reference_only():
        ref, _ = reference_search(arm, scene, start, [goal], margin, res)
    found = [ref]
    if jit.available():
        found.append(grid_astar.astar_search(arm, scene, start, [goal], margin, res)[0])
    for rows in found:
        np.testing.assert_array_equal(rows[[0, -1]], [start, goal])
        assert _length(rows) == pytest.approx(expected, rel=1e-9)
        assert certify_path(arm, scene, rows, margin=margin).ok
