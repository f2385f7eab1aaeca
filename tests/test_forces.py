"""Force laws and bubble tests, against finite differences and brute force."""

from __future__ import annotations

import numpy as np
import pytest

from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Circle, Polygon, Scene
from elastic.planners.certify import certify_path
from elastic.strip.bubbles import connected, node_times, removable
from elastic.strip.forces import (
    contraction,
    evasion_direction,
    evasion_weight,
    external_torques,
    external_torques_jacobian,
    repulsion_potential,
    repulsion_workspace,
    suppress_tangential,
)

ARM = PlanarArm((10.0, 7.0))
D0, KR = 3.0, 0.7


def _configs_in_range(scene: Scene, rng: np.random.Generator, count: int) -> np.ndarray:
    """Random configurations whose clearance is in (0.3, D0 - 0.3): a force acts, no contact."""
    q = rng.uniform(-np.pi, np.pi, (4000, 2))
    c = scene.clearance(ARM, q)
    q = q[(c > 0.3) & (c < D0 - 0.3)]
    assert len(q) >= count
    return q[:count]


def _fd_gradient(f, q: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """Central differences of a scalar function of a configuration ``(n,)``."""
    g = np.zeros_like(q)
    for k in range(q.size):
        e = np.zeros_like(q)
        e[k] = h
        g[k] = (f(q + e) - f(q - e)) / (2 * h)
    return g


@pytest.mark.parametrize(
    "obstacle",
    [Circle((4.0, 9.0), 1.5), Polygon([(3.0, 8.0), (6.0, 8.5), (5.0, 11.0)])],
    ids=["circle", "polygon"],
)
def test_external_torque_is_minus_gradient_of_potential(obstacle) -> None:
    scene = Scene([obstacle])
    rng = np.random.default_rng(0)
    for q in _configs_in_range(scene, rng, 12):

        def potential(x: np.ndarray) -> float:
            return float(repulsion_potential(scene.distances(ARM, x[None]), D0, KR)[0])

        gamma = external_torques(ARM, q[None], scene.distances(ARM, q[None]), D0, KR)[0]
        np.testing.assert_allclose(gamma, -_fd_gradient(potential, q), rtol=1e-5, atol=1e-6)


def test_external_torque_matches_clearance_potential_when_one_link_in_range() -> None:
    # Only the distal link is within d0 of the obstacle: U = k_r/2 (d0 - clearance)^2.
    scene = Scene([Circle((-7.0, 16.5), 1.0)])
    q = np.array([np.pi / 2, np.pi / 4])
    d = scene.distances(ARM, q[None])
    assert d.distance[0, 1, 0] < D0 < d.distance[0, 0, 0]

    def potential(x: np.ndarray) -> float:
        c = float(scene.clearance(ARM, x))
        return 0.5 * KR * max(D0 - c, 0.0) ** 2

    gamma = external_torques(ARM, q[None], d, D0, KR)[0]
    np.testing.assert_allclose(gamma, -_fd_gradient(potential, q), rtol=1e-6, atol=1e-8)


def test_jacobian_transpose_maps_force_by_virtual_work() -> None:
    # Gamma . dq = F . dp for a point rigidly attached to its link (finite differences of FK).
    rng = np.random.default_rng(1)
    arm = PlanarArm((3.0, 2.0, 1.5))
    h = 1e-6
    for _ in range(20):
        q = rng.uniform(-np.pi, np.pi, 3)
        link, s = int(rng.integers(0, 3)), rng.uniform(0, 1)
        force = rng.normal(size=2)

        def point(x: np.ndarray, link: int = link, s: float = s) -> np.ndarray:
            j = arm.fk(x)
            return j[link] + s * (j[link + 1] - j[link])

        p = point(q)
        gamma = arm.jacobian_at(q, link, p).T @ force
        for k in range(3):
            e = np.zeros(3)
            e[k] = h
            dp = (point(q + e) - point(q - e)) / (2 * h)
            assert gamma[k] == pytest.approx(force @ dp, abs=1e-6)


def test_suffix_sum_torques_equal_explicit_jacobian_transpose() -> None:
    arm = PlanarArm((3.0, 2.0, 1.5), link_radius=0.2)
    scene = Scene([Circle((2.0, 2.0), 0.5), Polygon([(-3.0, 1.0), (-2.0, 1.0), (-2.5, 2.0)])])
    q = np.random.default_rng(6).uniform(-np.pi, np.pi, (50, 3))
    d = scene.distances(arm, q)
    fast = external_torques(arm, q, d, D0, KR)
    assert np.abs(fast).max() > 0
    np.testing.assert_allclose(fast, external_torques_jacobian(arm, q, d, D0, KR), atol=1e-12)


def test_repulsion_is_zero_beyond_influence_distance() -> None:
    scene = Scene([Circle((30.0, 0.0), 1.0)])
    q = np.array([[np.pi / 2, 0.3]])
    d = scene.distances(ARM, q)
    assert np.all(d.distance > D0)
    assert np.all(repulsion_workspace(d, D0, KR) == 0)
    assert np.all(external_torques(ARM, q, d, D0, KR) == 0)


def test_step_along_external_force_increases_clearance() -> None:
    scene = Scene([Circle((-6.0, 11.0), 1.2), Polygon([(5.0, 5.0), (8.0, 5.0), (6.5, 8.0)])])
    rng = np.random.default_rng(2)
    q = _configs_in_range(scene, rng, 40)
    gamma = external_torques(ARM, q, scene.distances(ARM, q), D0, KR)
    unit = gamma / np.linalg.norm(gamma, axis=1, keepdims=True)
    before = scene.clearance(ARM, q)
    after = scene.clearance(ARM, q + 1e-4 * unit)
    assert np.all(after > before)


def test_contraction_is_minus_gradient_of_spring_energy() -> None:
    rng = np.random.default_rng(3)
    q = rng.normal(size=(6, 2))
    k_c = 0.3

    def energy(x: np.ndarray) -> float:
        return 0.5 * k_c * float(np.sum(np.diff(x, axis=0) ** 2))

    f = contraction(q, k_c)
    for j in range(1, 5):
        grad = _fd_gradient(lambda x, j=j: energy(np.vstack((q[:j], x, q[j + 1 :]))), q[j])
        np.testing.assert_allclose(f[j - 1], -grad, atol=1e-6)


def test_suppressed_force_is_normal_to_strip() -> None:
    rng = np.random.default_rng(4)
    q = rng.normal(size=(7, 2))
    force = rng.normal(size=(5, 2))
    out = suppress_tangential(force, q)
    tangent = q[2:] - q[:-2]
    np.testing.assert_allclose(np.sum(out * tangent, axis=1), 0.0, atol=1e-12)
    # Only the tangential part is removed: the difference is parallel to the tangent.
    diff = force - out
    assert np.allclose(diff[:, 0] * tangent[:, 1] - diff[:, 1] * tangent[:, 0], 0.0)


def test_node_times_follow_joint_speed_limit() -> None:
    q = np.array([[0.0, 0.0], [0.2, -0.1], [0.2, 0.5], [0.1, 0.5]])
    np.testing.assert_allclose(node_times(q, 2.0), [0.0, 0.1, 0.4, 0.45])


def test_connected_agrees_with_unbisected_certificate() -> None:
    scene = Scene([Circle((-8.0, 12.0), 1.0, velocity=(1.0, -0.5))])
    rng = np.random.default_rng(5)
    for _ in range(30):
        q = np.cumsum(rng.normal(0.0, 0.05, (6, 2)), axis=0) + np.array([np.pi / 2, np.pi / 4])
        t = node_times(q, 1.0)
        rho = scene.clearance(ARM, q, t)
        ok = connected(ARM, q, t, rho, scene.max_speed)
        cert = certify_path(ARM, scene, q, t, max_depth=0)
        assert cert.ok == bool(np.all(ok) and np.all(rho > 0))


def test_removable_nodes_are_never_adjacent_and_keep_strip_certified() -> None:
    scene = Scene([Circle((-14.5, 9.0), 1.0)])
    q = np.linspace([np.pi / 2, np.pi / 4], [3 * np.pi / 4, np.pi / 2], 40)
    t = node_times(q, 1.0)
    rho = scene.clearance(ARM, q, t)
    drop = removable(ARM, q, t, rho, 0.0, 0.7)
    assert drop.any() and not drop[0] and not drop[-1]
    assert not np.any(drop[1:] & drop[:-1])
    kept = q[~drop]
    assert certify_path(ARM, scene, kept, node_times(kept, 1.0), max_depth=0).ok


# ------------------------------------------------------------------------- the evasion's law
def test_evasion_weight_is_khatibs_magnitude() -> None:
    d0 = 2.0
    d = np.array([0.5, 1.0, 2.0, 3.0, np.nan, 1e-6, -0.5])
    w = evasion_weight(d, d0)
    np.testing.assert_allclose(w[:4], [1 / 0.5 - 1 / d0, 1 / 1.0 - 1 / d0, 0.0, 0.0])
    assert w[4] == 0.0  # nan: no push (the certificates refuse the configuration)
    np.testing.assert_allclose(w[5:], 1 / 1e-3 - 1 / d0)  # floored at contact and inside
    # w = sqrt(2 U / eta) for Khatib's U = eta/2 (1/d - 1/d0)^2.
    eta = 0.7
    u = 0.5 * eta * (1 / d[:2] - 1 / d0) ** 2
    np.testing.assert_allclose(w[:2], np.sqrt(2 * u / eta))


@pytest.mark.parametrize(
    "obstacle",
    [Circle((4.0, 9.0), 1.5), Polygon([(3.0, 8.0), (6.0, 8.5), (5.0, 11.0)])],
    ids=["circle", "polygon"],
)
def test_evasion_direction_is_the_gradient_of_its_potential(obstacle) -> None:
    """g = sum_p w_p J_p^T n_p = grad_q P with P = sum_p f(min(d_p, d0)),
    f(d) = ln(d / d0) - d / d0 + 1 (f' = w, f(d0) = 0): moving along g moves away."""
    scene = Scene([obstacle])
    rng = np.random.default_rng(8)

    def potential(x: np.ndarray) -> float:
        d = np.minimum(scene.distances(ARM, x).distance, D0)
        return float(np.sum(np.log(d / D0) - d / D0 + 1.0))

    for q in _configs_in_range(scene, rng, 10):
        g = evasion_direction(ARM, q, scene.distances(ARM, q), D0)
        np.testing.assert_allclose(g, _fd_gradient(potential, q), rtol=1e-5, atol=1e-6)
    far = Scene([Circle((30.0, 0.0), 1.0)])
    q = np.array([np.pi / 2, 0.3])
    assert np.all(evasion_direction(ARM, q, far.distances(ARM, q), D0) == 0)


# ------------------------------------------------------------------------- nan fails closed
def test_nan_clearance_never_connects_or_drops_a_node() -> None:
    q = np.linspace([np.pi / 2, np.pi / 4], [np.pi / 2 + 0.01, np.pi / 4], 5)
    t = node_times(q, 1.0)
    rho = np.full(5, 5.0)
    assert connected(ARM, q, t, rho, 0.0).all()
    assert removable(ARM, q, t, rho, 0.0, 0.7).any()
    rho[2] = np.nan
    np.testing.assert_array_equal(connected(ARM, q, t, rho, 0.0), [True, False, False, True])
    drop = removable(ARM, q, t, rho, 0.0, 0.7)
    assert not drop[1] and not drop[3]  # their neighbour's bubble is unknown: kept
