"""Tests of elastic.planners.ompl_check: the closed form against Scene.clearance, the dense oracle
and
certify_path, on random arms, scenes (circles, convex polygons, link radius) and configurations."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from elastic.errors import InputError
from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Circle, Polygon, Scene
from elastic.planners.certify import certify_path
from elastic.planners.ompl_check import TIE_MARGIN, ScalarClearance
from tests.oracle import clearance_dense, path_collides

SETTINGS = settings(max_examples=60, derandomize=True, deadline=None)
SEEDS = st.integers(0, 2**32 - 1)


def random_arm(rng: np.random.Generator) -> PlanarArm:
    """1-4 links of length 2-10, link radius 0 half the time, else up to 0.8."""
    n = int(rng.integers(1, 5))
    radius = 0.0 if rng.random() < 0.5 else float(rng.uniform(0.0, 0.8))
    return PlanarArm(rng.uniform(2.0, 10.0, n), link_radius=radius)


def random_scene(rng: np.random.Generator, reach: float) -> Scene:
    """1-6 circles and convex polygons (3-7 vertices) scattered over the arm's reach."""
    obstacles: list[Circle | Polygon] = []
    for _ in range(int(rng.integers(1, 7))):
        c = rng.uniform(-reach, reach, 2)
        size = rng.uniform(0.3, 3.0)
        if rng.random() < 0.5:
            obstacles.append(Circle(c, size))
            continue
        k = int(rng.integers(3, 8))
        gaps = rng.uniform(0.3, 1.0, k)
        angles = rng.uniform(0, 2 * np.pi) + 2 * np.pi * np.cumsum(gaps) / gaps.sum()
        obstacles.append(Polygon(c + size * np.stack((np.cos(angles), np.sin(angles)), -1)))
    return Scene(obstacles)


def world(seed: int) -> tuple[PlanarArm, Scene, np.ndarray]:
    """An arm, a scene and 200 configurations, a third of them near the obstacles' boundary."""
    rng = np.random.default_rng(seed)
    arm = random_arm(rng)
    scene = random_scene(rng, float(arm.reach[0]))
    q = rng.uniform(-np.pi, np.pi, (400, arm.n))
    rho = scene.clearance(arm, q)
    near = q[np.argsort(np.abs(rho))[:70]]  # the closest calls
    return arm, scene, np.concatenate((q[:130], near))


@SETTINGS
@given(SEEDS)
def test_clearance_is_scene_clearance_where_positive(seed: int) -> None:
    arm, scene, q = world(seed)
    check = ScalarClearance(arm, scene)
    ref = scene.clearance(arm, q)
    mine = np.array([check.clearance(row.tolist()) for row in q])
    apart = (ref > 1e-9) | (mine > 1e-9)
    np.testing.assert_allclose(mine[apart], ref[apart], rtol=0, atol=1e-9)
    # Overlapping: the one-state kernel says so too.
    assert np.all(mine[ref < -1e-9] <= 1e-12)


@SETTINGS
@given(SEEDS)
def test_free_never_accepts_a_colliding_state(seed: int) -> None:
    arm, scene, q = world(seed)
    check = ScalarClearance(arm, scene)
    free = np.array([check.free(row.tolist()) for row in q])
    ref = scene.clearance(arm, q)
    assert np.all(ref[free] > 0)  # strictly: the margin covers the rounding
    assert np.all(free[ref > TIE_MARGIN + 1e-12])  # and rejects nothing clearly free
    # The dense oracle's sampled clearance is never below the true one.
    assert np.all(clearance_dense(arm, scene, q[free]) > 0)


def motions_verdicts(seed: int) -> list[bool]:
    """Certify 25 random motions of a random world both ways; their common verdicts."""
    arm, scene, q = world(seed)
    check = ScalarClearance(arm, scene)
    rng = np.random.default_rng(seed)
    verdicts = []
    for _ in range(25):
        a = q[rng.integers(len(q))]
        b = a + rng.uniform(-0.6, 0.6, arm.n)
        verdict = check.certify(a.tolist(), b.tolist())
        assert verdict == certify_path(arm, scene, np.stack((a, b))).ok
        if verdict:
            assert not path_collides(arm, scene, np.stack((a, b)))
        verdicts.append(verdict)
    return verdicts


@settings(max_examples=25, derandomize=True, deadline=None)
@given(SEEDS)
def test_certify_is_certify_path_on_one_motion_and_free_between_samples(seed: int) -> None:
    motions_verdicts(seed)


def test_certify_sees_both_verdicts() -> None:
    verdicts = [v for seed in range(10) for v in motions_verdicts(seed)]
    assert 0.1 < np.mean(verdicts) < 0.9  # the property test above is not vacuous


def test_segment_through_a_polygon_with_no_vertex_near_collides() -> None:
    # The link (0,0)-(10,0) pierces a long thin box whose vertices are all 2 from the link:
    # only the separating-axis test can tell.
    box = Polygon([(4.0, -2.0), (6.0, -2.0), (6.0, 2.0), (4.0, 2.0)])
    arm = PlanarArm((10.0,))
    check = ScalarClearance(arm, Scene([box]))
    assert check.clearance([0.0]) == pytest.approx(-2.0)  # minus the least overlap (the box's y)
    assert not check.free([0.0])
    assert check.clearance([math.pi]) == pytest.approx(4.0)  # from (-10, 0) to the box's edge


def test_known_distances_with_link_radius() -> None:
    arm = PlanarArm((10.0, 7.0), link_radius=0.5)
    square = Polygon([(11.0, 2.0), (13.0, 2.0), (13.0, 4.0), (11.0, 4.0)])
    disc = Circle((0.0, -5.0), 1.0)
    check = ScalarClearance(arm, Scene([square, disc]))
    # q = 0: the arm lies on the x axis from 0 to 17; the square is 2 above it, the disc 5 below.
    assert check.clearance([0.0, 0.0]) == pytest.approx(2.0 - 0.5)
    assert ScalarClearance(arm, Scene([disc])).clearance([0.0, 0.0]) == pytest.approx(5 - 1 - 0.5)


def test_nan_counts_as_collision() -> None:
    arm = PlanarArm((10.0, 7.0))
    unknown = Circle.trusted(np.array([np.nan, 0.0]), 1.0, np.zeros(2))
    check = ScalarClearance(arm, Scene([Circle((50.0, 0.0), 1.0), unknown]))
    assert math.isnan(check.clearance([0.0, 0.0]))
    assert not check.free([0.0, 0.0])
    assert not check.certify([0.0, 0.0], [0.1, 0.0])
    clear = ScalarClearance(arm, Scene([Circle((50.0, 0.0), 1.0)]))
    for bad in ([math.nan, 0.0], [0.0, math.inf], [math.inf, -math.inf]):
        assert math.isnan(clear.clearance(bad))
        assert not clear.free(bad)
        assert not clear.certify([0.0, 0.0], bad)


def test_wrong_length_raises() -> None:
    check = ScalarClearance(PlanarArm((10.0, 7.0)), Scene([Circle((5.0, 5.0), 1.0)]))
    for bad in ([0.0], [0.0, 0.0, 0.0]):
        with pytest.raises(InputError, match="2 joint values"):
            check.clearance(bad)
        with pytest.raises(InputError, match="2 joint values"):
            check.free(bad)


def test_empty_scene_is_free_everywhere() -> None:
    check = ScalarClearance(PlanarArm((10.0, 7.0)), Scene())
    assert check.clearance([0.3, 2.0]) == math.inf
    assert check.free([0.3, 2.0])
    assert check.certify([0.0, 0.0], [3.0, -3.0])


def test_memo_starts_over_without_changing_verdicts(monkeypatch: pytest.MonkeyPatch) -> None:
    import elastic.planners.ompl_check as module

    arm, scene, q = world(3)
    pairs = [(q[i].tolist(), (q[i] + 0.3).tolist()) for i in range(60)]
    expected = [ScalarClearance(arm, scene).certify(a, b) for a, b in pairs]
    monkeypatch.setattr(module, "MEMO_SIZE", 5)
    check = ScalarClearance(arm, scene)
    assert [check.certify(a, b) for a, b in pairs] == expected
    assert len(check._memo) <= 5


class _FeatureArmDouble(PlanarArm):
    """Test double: a PlanarArm carrying issue 12's ``base`` and ``link_radii`` attributes (read by
    ScalarClearance), its own kinematics those of the plain arm at the origin."""

    def __init__(self, lengths, base, radii) -> None:
        super().__init__(lengths)
        self._base, self._radii = np.asarray(base, float), np.asarray(radii, float)

    @property  # type: ignore[override]
    def base(self) -> np.ndarray:
        return self._base

    @property  # type: ignore[override]
    def link_radii(self) -> np.ndarray:
        return self._radii


def test_base_and_per_link_radii() -> None:
    # A base at b is the plain arm among obstacles moved by -b; each link's radius is its own.
    lengths, base, radii = (6.0, 4.0, 3.0), (1.5, -2.0), (0.6, 0.3, 0.1)
    arm = _FeatureArmDouble(lengths, base, radii)
    obs = [Circle((7.0, 3.0), 1.0), Polygon([(-6.0, -8.0), (-3.0, -8.0), (-4.0, -5.0)])]
    moved = Scene([Circle((5.5, 5.0), 1.0), Polygon([(-7.5, -6.0), (-4.5, -6.0), (-5.5, -3.0)])])
    check = ScalarClearance(arm, Scene(obs))
    plain = PlanarArm(lengths)
    rng = np.random.default_rng(4)
    for q in rng.uniform(-np.pi, np.pi, (300, 3)):
        expected = float((moved.distances(plain, q).distance.min(axis=-1) - radii).min())
        got = check.clearance(tuple(q))
        if expected > 0:  # exact where positive (an overlapping polygon reports -radius)
            assert got == pytest.approx(expected, abs=1e-9)
        else:
            assert got <= 0
        assert check.free(tuple(q)) == (expected > TIE_MARGIN)


class _SelfCheckingArmDouble(PlanarArm):
    """Test double: a PlanarArm with issue 12's ``self_collision = True`` (Scene.clearance holds
    the self-distance once the arm branch lands; here it is the plain arm's)."""

    self_collision = True


def test_an_arm_checking_self_collision_is_measured_by_the_scene() -> None:
    arm = _SelfCheckingArmDouble((6.0, 4.0, 3.0), link_radius=0.2)
    scene = Scene([Circle((7.0, 3.0), 1.0), Circle((-5.0, -6.0), 2.0)])
    check = ScalarClearance(arm, scene)
    for q in np.random.default_rng(5).uniform(-np.pi, np.pi, (50, 3)):
        expected = float(scene.clearance(arm, q))
        assert check.clearance(tuple(q)) == expected
        assert check.free(tuple(q)) == (expected > TIE_MARGIN)
    assert math.isnan(check.clearance((0.0, math.nan, 0.0)))
    with pytest.raises(InputError):
        check.clearance((0.0, 1.0))
