"""The redundancy-resolving IK (bezier.ik): convergence, the null space, the obstacle gradient,
and the compiled tracker against the numpy reference (elastic.jit.reference_only)."""

from __future__ import annotations

import numpy as np
import pytest

from bezier.ik import obstacle_push, solve, task_step, track
from bezier.ik_types import COLLIDED, TRACKED, IKParams, limits_of
from elastic import jit
from elastic.errors import InputError
from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Circle, Polygon, Scene
from elastic.strip.task_consistent import project_null

ARMS = [PlanarArm((7.0, 6.0, 4.0)), PlanarArm((5.0, 4.0, 3.0, 3.0, 2.0))]


@pytest.mark.parametrize("arm", ARMS, ids=["3link", "5link"])
def test_converges_to_reachable_targets(arm: PlanarArm) -> None:
    rng = np.random.default_rng(3)
    p = IKParams(tolerance=1e-9)
    for _ in range(20):
        q_true = rng.uniform(-np.pi, np.pi, arm.n)
        target = arm.end_effector(q_true)
        q0 = q_true + rng.normal(0.0, 0.3, arm.n)
        q, err = solve(arm, target, q0, p, max_iterations=500)
        assert err <= 1e-9
        assert np.hypot(*(arm.end_effector(q) - target)) <= 1e-9  # measured independently


def test_unreachable_target_is_not_reached() -> None:
    arm = ARMS[0]
    _, err = solve(arm, np.array([30.0, 0.0]), np.zeros(3), IKParams(), max_iterations=300)
    assert err >= 30.0 - 17.0 - 1e-9


def test_task_step_is_the_damped_least_squares_solution() -> None:
    rng = np.random.default_rng(0)
    arm = ARMS[1]
    q = rng.uniform(-2, 2, (6, arm.n))
    jac = arm.jacobian(q)
    e = rng.normal(size=(6, 2))
    lam = 0.3
    got = task_step(jac, e, lam)
    for k in range(6):  # argmin |J dq - e|^2 + lam^2 |dq|^2, by the normal equations
        j = jac[k]
        want = np.linalg.solve(j.T @ j + lam**2 * np.eye(arm.n), j.T @ e[k])
        np.testing.assert_allclose(got[k], want, atol=1e-10)


@pytest.mark.parametrize("arm", ARMS, ids=["3link", "5link"])
def test_null_space_term_keeps_the_end_effector_to_first_order(arm: PlanarArm) -> None:
    """x(q + eps N z) - x(q) = O(eps^2) (finite differences), while x moves O(eps) along z."""
    rng = np.random.default_rng(1)
    for _ in range(10):
        q = rng.uniform(-np.pi, np.pi, arm.n)
        z = rng.normal(size=arm.n)
        nz = project_null(arm.jacobian(q), z, 0.05)
        assert np.linalg.norm(nz) > 1e-3  # a real motion of the joints
        x0 = arm.end_effector(q)
        moved = []
        for eps in (1e-3, 5e-4):
            moved.append(np.hypot(*(arm.end_effector(q + eps * nz) - x0)) / eps)
        # The velocity J N z is zero: the difference quotient shrinks with eps (second order).
        assert moved[0] < 1e-2 * np.linalg.norm(nz)
        assert moved[1] < 0.6 * moved[0] + 1e-9
        free = np.hypot(*(arm.end_effector(q + 1e-3 * z) - x0)) / 1e-3
        assert free > 10 * moved[0]  # the unprojected z does move the end effector


def test_obstacle_push_is_minus_the_potential_gradient() -> None:
    """sum_p J_p^T (d0 - d)^+ n_p = -grad U, U = 1/2 sum max(d0 - d, 0)^2 (central differences)."""
    arm = ARMS[0]
    scene = Scene([Circle((8.0, 5.0), 1.5), Polygon([(2, -9), (6, -9), (5, -6)])])
    kern = scene.kernel(arm)
    d0 = 4.0

    def potential(q: np.ndarray) -> float:
        d = scene.distances(arm, q).distance
        return float(0.5 * np.sum(np.maximum(d0 - d, 0.0) ** 2))

    rng = np.random.default_rng(2)
    checked = 0
    for _ in range(40):
        q = rng.uniform(-np.pi, np.pi, arm.n)
        if not scene.clearance(arm, q) > 0.2:
            continue
        push = obstacle_push(kern, q[None], d0)[0]
        h = 1e-6
        grad = np.array(
            [(potential(q + h * e) - potential(q - h * e)) / (2 * h) for e in np.eye(arm.n)]
        )
        np.testing.assert_allclose(push, -grad, atol=1e-5 * (1 + np.abs(grad).max()))
        checked += np.any(grad != 0)
    assert checked >= 5


def _curve(arm: PlanarArm, q0: np.ndarray, q1: np.ndarray, count: int) -> np.ndarray:
    a, b = arm.end_effector(np.stack((q0, q1)))
    mid = 0.5 * (a + b) + np.array([1.5, -1.0])
    t = np.linspace(0, 1, count)[:, None]
    return ((1 - t) ** 2 * a + 2 * t * (1 - t) * mid + t**2 * b)[None]


@pytest.mark.skipif(not jit.available(), reason="numba is not installed")
@pytest.mark.parametrize("arm", ARMS, ids=["3link", "5link"])
def test_compiled_tracker_agrees_with_the_numpy_reference(arm: PlanarArm) -> None:
    rng = np.random.default_rng(5)
    scene = Scene([Circle((6.0, 6.0), 1.5), Polygon([(-8, -2), (-5, -2), (-6, 1)])])
    params = IKParams()
    statuses = set()
    for _ in range(6):
        q0, q1 = rng.uniform(-2, 2, (2, arm.n))
        if not np.all(scene.clearance(arm, np.stack((q0, q1))) > 0):
            continue
        pts = _curve(arm, q0, q1, 60)
        kern = scene.kernel(arm)
        fast = track(arm, kern, pts, q0, q1, params, limits_of(arm), 0.0, 0.1)
        with jit.reference_only():
            ref = track(arm, scene.kernel(arm), pts, q0, q1, params, limits_of(arm), 0.0, 0.1)
        np.testing.assert_array_equal(fast.status, ref.status)
        np.testing.assert_array_equal(fast.rows, ref.rows)
        # A collided curve's failing row may differ: a pair touching the centreline (a polygon
        # overlapping a link) pushes only in the reference (_kernels_ik's docstring).
        keep = fast.rows - (fast.status == COLLIDED)
        for c in range(len(keep)):
            np.testing.assert_allclose(fast.q[c, : keep[c]], ref.q[c, : keep[c]], atol=1e-9)
            np.testing.assert_allclose(fast.error[c, : keep[c]], ref.error[c, : keep[c]], atol=1e-9)
        statuses.add(int(fast.status[0]))
    assert statuses  # something was compared


def test_tracking_stops_at_a_collision_and_reaches_the_goal_otherwise() -> None:
    arm = ARMS[0]
    q0, q1 = np.array([0.3, 0.4, 0.2]), np.array([1.2, 0.3, -0.2])
    pts = _curve(arm, q0, q1, 40)
    free = track(arm, None, pts, q0, q1, IKParams(), limits_of(arm), 0.0, 0.1)
    assert free.status[0] == TRACKED
    end = free.q[0, free.rows[0] - 1]
    assert np.max(np.abs(end - q1)) <= 1e-9  # homed onto the goal posture
    assert np.all(free.error[0, : free.rows[0]] <= IKParams().tolerance)
    # An obstacle on the end effector's path: the task cannot avoid it.
    scene = Scene([Circle(pts[0, 20], 0.5)])
    hit = track(arm, scene.kernel(arm), pts, q0, q1, IKParams(), limits_of(arm), 0.0, 0.1)
    assert hit.status[0] == COLLIDED
    assert hit.rows[0] <= 21
    assert np.isnan(hit.q[0, hit.rows[0] :]).all()


def test_bad_params_raise() -> None:
    with pytest.raises(InputError):
        IKParams(damping=0.0)
    with pytest.raises(InputError):
        IKParams(iterations=0)
    with pytest.raises(InputError):
        IKParams(posture_gain=2.0)
