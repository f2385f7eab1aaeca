"""The (q, t) reachability sweep (elastic.spacetime.sweep): the compiled kernel against the numpy
reference, the lattice's window and moves, and what the sets mean."""

from __future__ import annotations

import math

import numpy as np
import pytest

from elastic import Circle, PlanarArm, Polygon, Scene, jit
from elastic.geometry.arm import PRESETS
from elastic.spacetime import Margin, warm_up
from elastic.spacetime.sweep import (
    STAY,
    move_order,
    run_sweep,
    sweep_problem,
    sweep_reference,
)

TRI = np.array([(0.0, 0.0), (3.0, 0.0), (1.0, 2.0)])


def _problem(arm, scene, start, goal, res_deg=6.0, horizon=0.8, v=1.0, margin=None):
    h = math.radians(res_deg)
    dt = h / v
    steps = math.ceil(horizon / dt - 1e-9)
    margin = margin or Margin()
    start, goal = np.asarray(start, float), np.asarray(goal, float)
    return sweep_problem(arm, scene, start, goal, margin, h, 1, dt, steps, v * dt), margin


CASES = [
    (PlanarArm((10.0,), link_radius=0.3), [Circle((6.0, 5.0), 1.0, (0.0, -3.0))], [0.0], [0.6]),
    (
        PlanarArm((10.0, 7.0), link_radius=0.2),
        [
            Circle((12.0, 6.0), 1.2, (-1.0, -0.5)),
            Circle((0.0, 14.0), 1.0, path=([0.5, 1.0], [(3.0, 12.0), (5.0, 12.0)])),
            Polygon(TRI + np.array((8.0, -8.0)), (0.0, 2.0)),
        ],
        [0.0, 0.3],
        [0.5, -0.2],
    ),
    (PRESETS["3link"], [Circle((9.0, 8.0), 1.5, (-1.0, 0.0))], [0.2, 0.4, -0.3], [0.6, 0.0, 0.2]),
    (PlanarArm((10.0, 7.0), joint_limits=((-0.3, 0.5), None)), [], [0.0, 1.0], [0.4, 0.0]),
]


@pytest.mark.skipif(not jit.available(), reason="numba is not installed")
@pytest.mark.parametrize("case", range(len(CASES)))
def test_compiled_and_numpy_sweeps_reach_the_same_cells(case: int) -> None:
    arm, obstacles, start, goal = CASES[case]
    scene = Scene(obstacles)
    res = 10.0 if arm.n == 3 else 6.0
    problem, margin = _problem(arm, scene, start, goal, res_deg=res)
    fast = run_sweep(arm, scene, problem, margin)
    with jit.reference_only():
        ref = run_sweep(arm, scene, problem, margin)
    np.testing.assert_array_equal(fast[0], ref[0])
    np.testing.assert_array_equal(fast[1], ref[1])
    assert fast[2] == ref[2] > 0
    reached = (fast[0] >= 0).sum(axis=1)
    assert reached[0] == 1 and reached[-1] > 1  # the sets grow from the start


def test_moves_stay_first_then_smallest_and_cover_the_box() -> None:
    moves = move_order(2, 1)
    assert moves.shape == (9, 2) and np.all(moves[0] == 0)
    assert np.all(np.abs(moves[1:5]).sum(axis=1) == 1) and np.all(np.abs(moves[5:]).sum(1) == 2)
    assert len({tuple(m) for m in move_order(3, 1)}) == 27


def test_the_window_is_cut_to_the_joint_limits() -> None:
    arm = PlanarArm((10.0, 7.0), joint_limits=((-0.2, 0.3), None))
    problem, _ = _problem(arm, Scene([]), [0.0, 0.0], [0.2, 0.0])
    cells = problem.coords(np.arange(problem.size))
    q = problem.configs(cells)
    assert np.all((q[:, 0] >= -0.2) & (q[:, 0] <= 0.3))
    assert q[:, 0].min() - problem.h < -0.2 and q[:, 0].max() + problem.h > 0.3  # nothing lost
    assert problem.shape[1] == 2 * problem.steps + 1


def test_in_free_space_the_sets_are_the_speed_limited_boxes() -> None:
    arm = PlanarArm((10.0, 7.0))
    problem, margin = _problem(arm, Scene([]), [0.0, 0.0], [0.3, -0.25])
    parent, goal_parent, _ = sweep_reference(arm, Scene([]), problem, margin)
    for k in range(problem.steps + 1):
        cells = problem.coords(np.flatnonzero(parent[k] >= 0))
        assert len(cells) == (2 * k + 1) ** 2 and np.abs(cells).max(initial=0) == k
    # the goal node: first reached when a cell within one step of it is reached, then stayed at
    gap = np.max(np.abs(np.array([0.3, -0.25]))) / problem.h
    first = int(np.flatnonzero(goal_parent != -1)[0])
    assert first == math.ceil(gap - 1e-9) and np.all(goal_parent[first + 1 :] == STAY)


def test_a_static_wall_is_never_entered() -> None:
    arm = PlanarArm((10.0, 7.0), link_radius=0.2)
    scene = Scene([Circle((9.0, 9.0), 2.0)])
    problem, margin = _problem(arm, scene, [0.0, 0.0], [1.2, 0.0], horizon=1.2)
    parent, _, _ = sweep_reference(arm, scene, problem, margin)
    reached = np.flatnonzero((parent >= 0).any(axis=0))
    q = problem.configs(problem.coords(reached))
    assert np.all(scene.clearance(arm, q) > margin.epsilon)


def test_warm_up_compiles_once_and_changes_nothing() -> None:
    warm_up()
    warm_up()  # idempotent
    arm, obstacles, start, goal = CASES[1]
    problem, margin = _problem(arm, Scene(obstacles), start, goal)
    parent, _, _ = run_sweep(arm, Scene(obstacles), problem, margin)
    assert parent[0].max() == 0
