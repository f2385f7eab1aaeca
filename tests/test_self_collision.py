"""Tests of elastic.geometry.self_collision: brute-force distances, the repulsion as a gradient,
both paths.

The self-distance is checked against points sampled on the link capsules (an independent,
slow computation), the repulsion's torques against central differences of its potential, and
the compiled kernels against the numpy reference. The clearance carries it as one more term.
"""

from __future__ import annotations

import numpy as np
import pytest

from elastic import jit
from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Circle, Scene
from elastic.geometry.self_collision import pair_distances, self_clearance, self_repulsion


def _arm(seed: int, n: int) -> PlanarArm:
    rng = np.random.default_rng(seed)
    return PlanarArm(
        rng.uniform(1.0, 5.0, n),
        link_radius=rng.uniform(0.0, 0.4, n),
        base=rng.uniform(-3, 3, 2),
        self_collision=True,
    )


def _capsule_points(a: np.ndarray, b: np.ndarray, r: float, m: int = 120, k: int = 24):
    """``(m k + m, 2)`` points on the capsule's boundary circles around its centreline samples,
    and the centreline samples themselves (so a zero radius is a segment)."""
    s = np.linspace(0.0, 1.0, m)[:, None]
    line = a + s * (b - a)
    phi = np.linspace(0.0, 2 * np.pi, k, endpoint=False)
    ring = r * np.stack((np.cos(phi), np.sin(phi)), -1)
    return np.concatenate(((line[:, None, :] + ring[None]).reshape(-1, 2), line))


def _brute(arm: PlanarArm, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(surface (P,), centreline (P,))``: least distances between sampled points per pair."""
    a, b = arm.segments(q)
    surf, line = [], []
    for i, j in arm.self_pairs.tolist():
        pi = _capsule_points(a[i], b[i], arm.link_radii[i])
        pj = _capsule_points(a[j], b[j], arm.link_radii[j])
        d = np.sqrt(((pi[:, None, :] - pj[None, :, :]) ** 2).sum(-1))
        surf.append(d.min())
        s = np.linspace(0, 1, 400)[:, None]
        li, lj = a[i] + s * (b[i] - a[i]), a[j] + s * (b[j] - a[j])
        line.append(np.sqrt(((li[:, None] - lj[None]) ** 2).sum(-1)).min())
    return np.array(surf), np.array(line)


@pytest.mark.parametrize("seed", range(6))
def test_self_distances_against_brute_force_sampling(seed: int) -> None:
    n = 3 + seed % 3
    arm = _arm(seed, n)
    rng = np.random.default_rng(seed + 100)
    apart = overlapping = 0
    for q in rng.uniform(-np.pi, np.pi, (24, n)):
        with jit.reference_only():
            dist = pair_distances(arm, q)[0]
        surf, line = _brute(arm, q)
        i, j = arm.self_pairs[:, 0], arm.self_pairs[:, 1]
        rsum = arm.link_radii[i] + arm.link_radii[j]
        spacing = arm.lengths.max() / 119  # the samples' spacing along a centreline
        free = dist > 0
        # apart: the sampled capsule points are never closer than the distance, and come
        # within the sampling error of it
        assert np.all(surf[free] >= dist[free] - 1e-9)
        assert np.all(surf[free] <= dist[free] + spacing + 0.02)
        # overlapping: the centrelines come within the radii's sum
        assert np.all(line[~free] <= rsum[~free] + 1e-2)
        apart += int(free.sum())
        overlapping += int((~free).sum())
        assert self_clearance(arm, q) == pytest.approx(dist.min(), abs=1e-12)
    assert apart >= 5 and overlapping >= 1  # both cases were exercised


def test_crossing_centrelines_and_a_folded_arm() -> None:
    arm = PlanarArm((4.0, 2.0, 4.0), self_collision=True)
    # link 1 folds back by 135 deg and link 2 by another 135 deg: link 2 crosses link 0
    q = np.array([0.0, 3 * np.pi / 4, 3 * np.pi / 4])
    a, b = arm.segments(q)
    assert b[2][1] < 0 < a[2][1]  # link 2 runs from above the x axis to below it, over link 0
    for ref in (True, False):
        if ref:
            with jit.reference_only():
                d = self_clearance(arm, q)
        else:
            d = self_clearance(arm, q)
        assert d == 0.0
    thick = PlanarArm((4.0, 2.0, 4.0), link_radius=(0.2, 0.1, 0.3), self_collision=True)
    assert self_clearance(thick, q) == pytest.approx(-0.5)
    straight = np.zeros(3)
    assert self_clearance(thick, straight) == pytest.approx(2.0 - 0.5)


def _potential(arm: PlanarArm, q: np.ndarray, d0: float, k_r: float) -> float:
    with jit.reference_only():
        d = pair_distances(arm, q)[0]
    return float(0.5 * k_r * np.sum(np.maximum(d0 - d, 0.0) ** 2))


@pytest.mark.parametrize("seed", range(6))
def test_self_repulsion_is_minus_the_potentials_gradient(seed: int) -> None:
    n = 3 + seed % 4
    arm = _arm(seed + 20, n)
    rng = np.random.default_rng(seed)
    d0, k_r, h = 3.0, 0.7, 1e-6
    checked = 0
    for q in rng.uniform(-2.5, 2.5, (20, n)):
        with jit.reference_only():
            d = pair_distances(arm, q)[0]
            _, torque = self_repulsion(arm, q[None], d0, k_r)
        if not np.any(d < d0) or np.any(np.abs(d) < 1e-3) or np.any(d <= -0.0):
            continue  # no force, or a touching or crossing pair (no gradient there)
        assert torque is not None
        grad = np.array(
            [
                (_potential(arm, q + h * e, d0, k_r) - _potential(arm, q - h * e, d0, k_r))
                / (2 * h)
                for e in np.eye(n)
            ]
        )
        np.testing.assert_allclose(torque[0], -grad, atol=1e-4)
        checked += 1
    assert checked >= 3


@pytest.mark.skipif(not jit.available(), reason="numba is not installed")
@pytest.mark.parametrize("seed", range(5))
def test_compiled_self_terms_agree_with_the_reference(seed: int) -> None:
    n = 3 + seed % 4
    arm = _arm(seed + 40, n)
    q = np.random.default_rng(seed).uniform(-np.pi, np.pi, (200, n))
    fast_c = self_clearance(arm, q)
    fast = self_repulsion(arm, q, 2.0, 1.3)
    with jit.reference_only():
        ref_c = self_clearance(arm, q)
        ref = self_repulsion(arm, q, 2.0, 1.3)
    np.testing.assert_allclose(fast_c, ref_c, rtol=0, atol=1e-12)
    np.testing.assert_allclose(fast[0], ref[0], rtol=0, atol=1e-12)
    assert fast[1] is not None and ref[1] is not None
    np.testing.assert_allclose(fast[1], ref[1], rtol=0, atol=1e-10)


def test_the_clearance_carries_the_self_distance() -> None:
    arm = PlanarArm((4.0, 2.0, 4.0), link_radius=0.1, self_collision=True)
    plain = PlanarArm((4.0, 2.0, 4.0), link_radius=0.1)
    folded = np.array([[0.0, 3 * np.pi / 4, 3 * np.pi / 4], [0.0, 0.0, 0.0]])
    empty = Scene()
    far = Scene([Circle((30.0, 30.0), 1.0)])
    for scene in (empty, far):
        own = scene.clearance(arm, folded)
        assert own[0] < 0  # in collision with itself, whatever the obstacles
        assert own[1] == pytest.approx(min(2.0 - 0.2, float(scene.clearance(plain, folded[1]))))
        assert scene.clearance(plain, folded)[0] > 0


def test_the_evasion_direction_moves_the_arm_away_from_itself() -> None:
    """Along the self-evasion direction the self-distance grows (a directional difference)."""
    from elastic.control.evasion import self_evasion_direction

    arm = PlanarArm((4.0, 2.0, 4.0, 2.0), link_radius=0.1, self_collision=True)
    rng = np.random.default_rng(5)
    checked = 0
    for q in rng.uniform(-2.8, 2.8, (60, 4)):
        with jit.reference_only():
            d = pair_distances(arm, q)[0]
        if not (0.01 < d.min() < 1.5) or np.sort(d)[1] - d.min() < 0.05:
            continue  # no close pair, or two pairs competing for the minimum
        g = self_evasion_direction(arm, q, 1.5)
        assert np.any(g)
        h = 1e-5 / np.abs(g).max()
        assert self_clearance(arm, q + h * g) > self_clearance(arm, q)
        checked += 1
    assert checked >= 3
    far = PlanarArm((4.0, 2.0, 4.0), self_collision=True)
    np.testing.assert_array_equal(self_evasion_direction(far, np.zeros(3), 1.5), 0.0)
