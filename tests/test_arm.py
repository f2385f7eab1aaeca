"""Tests of elastic.geometry.arm: known answers, finite-difference Jacobians, ik/fk round trips,
errors."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bezier.paper import PARK
from elastic.errors import InputError, UnknownOptionError, UnreachableError
from elastic.geometry.arm import PlanarArm

SETTINGS = settings(max_examples=60, derandomize=True, deadline=None)


def central_difference(f, q: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """``(2, n)`` numerical Jacobian of ``f: (n,) -> (2,)`` at ``q``."""
    cols = []
    for k in range(q.size):
        dq = np.zeros_like(q)
        dq[k] = h
        cols.append((f(q + dq) - f(q - dq)) / (2 * h))
    return np.stack(cols, axis=-1)


def test_fk_known_answer_paper_park() -> None:
    arm = PlanarArm((10.0, 7.0))
    joints = arm.fk(PARK)
    c = 7.0 / np.sqrt(2.0)
    np.testing.assert_allclose(joints[0], [0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(joints[1], [0.0, 10.0], atol=1e-12)
    np.testing.assert_allclose(joints[2], [-c, 10.0 + c], atol=1e-12)
    np.testing.assert_allclose(joints[2], [-4.949747468, 14.949747468], atol=1e-8)
    np.testing.assert_allclose(arm.end_effector(PARK), joints[2])


def test_fk_three_link_straight_and_folded() -> None:
    arm = PlanarArm((1.0, 2.0, 3.0))
    np.testing.assert_allclose(arm.fk([0, 0, 0]), [[0, 0], [1, 0], [3, 0], [6, 0]], atol=1e-12)
    np.testing.assert_allclose(arm.end_effector([0, np.pi, 0]), [-4, 0], atol=1e-12)
    np.testing.assert_allclose(arm.end_effector([np.pi / 2, 0, 0]), [0, 6], atol=1e-12)


def test_fk_link_lengths_preserved() -> None:
    arm = PlanarArm((10.0, 7.0, 3.0))
    q = np.random.default_rng(1).uniform(-4, 4, (50, 3))
    links = np.linalg.norm(np.diff(arm.fk(q), axis=-2), axis=-1)
    np.testing.assert_allclose(links, np.broadcast_to(arm.lengths, (50, 3)), rtol=1e-12)


def test_batched_shapes() -> None:
    arm = PlanarArm((10.0, 7.0, 2.0))
    q = np.random.default_rng(2).uniform(-3, 3, (4, 5, 3))
    assert arm.fk(q).shape == (4, 5, 4, 2)
    assert arm.end_effector(q).shape == (4, 5, 2)
    a, b = arm.segments(q)
    assert a.shape == b.shape == (4, 5, 3, 2)
    assert arm.jacobian(q).shape == (4, 5, 2, 3)
    assert arm.jacobian(q, 1, np.full((4, 5), 0.3)).shape == (4, 5, 2, 3)
    assert arm.fk(q[0, 0]).shape == (4, 2)
    # Batched results equal the per-configuration ones.
    np.testing.assert_allclose(arm.fk(q)[2, 3], arm.fk(q[2, 3]))
    np.testing.assert_allclose(arm.jacobian(q)[1, 4], arm.jacobian(q[1, 4]))


def test_segments_are_consecutive_joints() -> None:
    arm = PlanarArm((10.0, 7.0))
    q = np.array([[0.3, -1.2], [2.0, 0.5]])
    a, b = arm.segments(q)
    joints = arm.fk(q)
    np.testing.assert_array_equal(a, joints[:, :-1])
    np.testing.assert_array_equal(b, joints[:, 1:])


def test_reach_is_suffix_sum_of_lengths() -> None:
    arm = PlanarArm((10.0, 7.0, 3.0))
    np.testing.assert_allclose(arm.reach, [20.0, 10.0, 3.0])


@pytest.mark.parametrize("lengths", [(10.0, 7.0), (3.0, 2.0, 1.5)])
def test_jacobian_end_effector_matches_finite_differences(lengths: tuple[float, ...]) -> None:
    arm = PlanarArm(lengths)
    rng = np.random.default_rng(3)
    for q in rng.uniform(-np.pi, np.pi, (20, arm.n)):
        numeric = central_difference(arm.end_effector, q)
        np.testing.assert_allclose(arm.jacobian(q), numeric, atol=1e-6)


@pytest.mark.parametrize("lengths", [(10.0, 7.0), (3.0, 2.0, 1.5)])
def test_jacobian_of_link_point_matches_finite_differences(lengths: tuple[float, ...]) -> None:
    arm = PlanarArm(lengths)
    rng = np.random.default_rng(4)
    for q in rng.uniform(-np.pi, np.pi, (10, arm.n)):
        for link in range(arm.n):
            for s in (0.0, 0.37, 1.0):

                def point(qq: np.ndarray, link: int = link, s: float = s) -> np.ndarray:
                    j = arm.fk(qq)
                    return j[link] + s * (j[link + 1] - j[link])

                numeric = central_difference(point, q)
                np.testing.assert_allclose(arm.jacobian(q, link, s), numeric, atol=1e-6)


def test_jacobian_batched_s_matches_per_element() -> None:
    arm = PlanarArm((3.0, 2.0, 1.5))
    rng = np.random.default_rng(5)
    q = rng.uniform(-3, 3, (6, 3))
    s = rng.uniform(0, 1, 6)
    batched = arm.jacobian(q, 1, s)
    for i in range(6):
        np.testing.assert_allclose(batched[i], arm.jacobian(q[i], 1, s[i]))


def test_jacobian_at_world_point_matches_finite_differences() -> None:
    arm = PlanarArm((3.0, 2.0, 1.5))
    rng = np.random.default_rng(6)
    off = np.array([0.4, -0.7])
    for q in rng.uniform(-np.pi, np.pi, (10, 3)):
        joints = arm.fk(q)
        for link in range(3):
            # A point rigidly attached to the link, off its centreline.
            theta = np.sum(q[: link + 1])
            rot = np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])
            p = joints[link] + rot @ off

            def attached(qq: np.ndarray, link: int = link) -> np.ndarray:
                th = np.sum(qq[: link + 1])
                r = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
                return arm.fk(qq)[link] + r @ off

            numeric = central_difference(attached, q)
            np.testing.assert_allclose(arm.jacobian_at(q, link, p), numeric, atol=1e-6)
            np.testing.assert_allclose(arm.jacobian_at(q, link, p, joints), numeric, atol=1e-6)


def test_jacobian_at_with_link_array() -> None:
    arm = PlanarArm((3.0, 2.0, 1.5))
    rng = np.random.default_rng(7)
    q = rng.uniform(-3, 3, (5, 3))
    links = np.array([0, 2, 1, 1, 0])
    p = rng.uniform(-2, 2, (5, 2))
    batched = arm.jacobian_at(q, links, p)
    for i in range(5):
        np.testing.assert_allclose(batched[i], arm.jacobian_at(q[i], int(links[i]), p[i]))
        assert np.all(batched[i][:, links[i] + 1 :] == 0)


def test_jacobian_bad_link_raises() -> None:
    arm = PlanarArm((10.0, 7.0))
    with pytest.raises(InputError):
        arm.jacobian(PARK, link=2)
    with pytest.raises(InputError):
        arm.jacobian(PARK, link=-1)


def _reachable_point(r_frac: float, angle: float, arm: PlanarArm) -> np.ndarray:
    l1, l2 = arm.lengths
    lo, hi = abs(l1 - l2), l1 + l2
    r = lo + (hi - lo) * r_frac
    return np.array([r * np.cos(angle), r * np.sin(angle)])


@SETTINGS
@given(
    r_frac=st.floats(0.001, 0.999),
    angle=st.floats(-np.pi, np.pi),
    elbow=st.sampled_from(["up", "down"]),
    lengths=st.sampled_from([(10.0, 7.0), (4.0, 4.0), (2.0, 5.0)]),
)
def test_ik_fk_round_trip_both_elbows(
    r_frac: float, angle: float, elbow: str, lengths: tuple[float, float]
) -> None:
    arm = PlanarArm(lengths)
    xy = _reachable_point(r_frac, angle, arm)
    q = arm.ik(xy, elbow=elbow)  # type: ignore[arg-type]
    np.testing.assert_allclose(arm.end_effector(q), xy, atol=1e-9 * (1 + np.abs(xy).max()))
    assert -np.pi < q[0] <= np.pi
    if elbow == "up":
        assert 0.0 <= q[1] <= np.pi
    else:
        assert -np.pi <= q[1] <= 0.0
    assert arm.elbow_of(q) == elbow or abs(np.sin(q[1])) < 1e-9


def test_ik_batched_round_trip() -> None:
    arm = PlanarArm((10.0, 7.0))
    rng = np.random.default_rng(8)
    xy = np.stack(
        [_reachable_point(f, a, arm) for f, a in rng.uniform([0.01, -3], [0.99, 3], (30, 2))]
    ).reshape(5, 6, 2)
    for elbow in ("up", "down"):
        q = arm.ik(xy, elbow)
        assert q.shape == (5, 6, 2)
        np.testing.assert_allclose(arm.end_effector(q), xy, atol=1e-9)


def test_ik_of_paper_park_recovers_it() -> None:
    arm = PlanarArm((10.0, 7.0))
    np.testing.assert_allclose(arm.ik(arm.end_effector(PARK), "up"), PARK, atol=1e-12)


@pytest.mark.parametrize("r", [0.0, 1.0, 2.9, 17.01, 30.0])
def test_ik_unreachable_outside_annulus(r: float) -> None:
    arm = PlanarArm((10.0, 7.0))  # reachable radii [3, 17]
    for elbow in ("up", "down"):
        with pytest.raises(UnreachableError):
            arm.ik([r * np.cos(0.7), r * np.sin(0.7)], elbow)


def test_ik_annulus_boundary_is_reachable() -> None:
    arm = PlanarArm((10.0, 7.0))
    for r in (3.0, 17.0):
        xy = np.array([0.0, r])
        np.testing.assert_allclose(arm.end_effector(arm.ik(xy)), xy, atol=1e-7)


def test_ik_unknown_elbow() -> None:
    arm = PlanarArm((10.0, 7.0))
    with pytest.raises(UnknownOptionError) as err:
        arm.ik([5.0, 5.0], elbow="left")  # type: ignore[arg-type]
    assert "up" in str(err.value) and "down" in str(err.value)


def test_ik_needs_two_links_and_xy_shape() -> None:
    with pytest.raises(InputError):
        PlanarArm((1.0, 2.0, 3.0)).ik([1.0, 1.0])
    arm = PlanarArm((10.0, 7.0))
    with pytest.raises(InputError):
        arm.ik([1.0, 1.0, 1.0])
    with pytest.raises(InputError):
        arm.ik([np.nan, 5.0])


@pytest.mark.parametrize(
    "lengths", [(), (10.0, -7.0), (0.0, 7.0), (np.nan, 7.0), (np.inf, 1.0), "ab", ((1.0, 2.0),)]
)
def test_bad_lengths_raise_input_error(lengths: object) -> None:
    with pytest.raises(InputError):
        PlanarArm(lengths)  # type: ignore[arg-type]


@pytest.mark.parametrize("radius", [-0.1, np.nan, np.inf, "x"])
def test_bad_link_radius_raises_input_error(radius: object) -> None:
    with pytest.raises(InputError):
        PlanarArm((10.0, 7.0), link_radius=radius)  # type: ignore[arg-type]


def test_wrong_configuration_shape_raises() -> None:
    arm = PlanarArm((10.0, 7.0))
    for q in ([1.0, 2.0, 3.0], 1.0, np.zeros((4, 3))):
        with pytest.raises(InputError):
            arm.fk(q)
        with pytest.raises(InputError):
            arm.jacobian(q)


def test_lengths_are_read_only() -> None:
    arm = PlanarArm((10.0, 7.0))
    with pytest.raises(ValueError):
        arm.lengths[0] = 1.0
    with pytest.raises(ValueError):
        arm.reach[0] = 1.0


def test_elbow_of() -> None:
    assert PlanarArm.elbow_of(PARK) == "up"
    assert PlanarArm.elbow_of((0.0, -0.5)) == "down"
    assert PlanarArm.elbow_of((0.0, 2 * np.pi - 0.5)) == "down"
    assert PlanarArm.elbow_of((0.0, -2 * np.pi + 0.5)) == "up"


# ----------------------------------------------------------------- n links: base, radii, limits


def _random_arm(rng: np.random.Generator, n: int, **kw) -> PlanarArm:
    return PlanarArm(rng.uniform(0.5, 6.0, n), base=rng.uniform(-5, 5, 2), **kw)


@given(n=st.integers(2, 6), seed=st.integers(0, 2**31 - 1), s=st.floats(0.0, 1.0))
@SETTINGS
def test_jacobian_of_any_point_of_an_n_link_arm_with_a_base(n: int, seed: int, s: float) -> None:
    rng = np.random.default_rng(seed)
    arm = _random_arm(rng, n)
    q = rng.uniform(-np.pi, np.pi, n)
    link = int(rng.integers(0, n))

    def point(qq: np.ndarray) -> np.ndarray:
        j = arm.fk(qq)
        return j[link] + s * (j[link + 1] - j[link])

    np.testing.assert_allclose(arm.jacobian(q, link, s), central_difference(point, q), atol=1e-6)
    # a world point attached to the link off its centreline moves with it rigidly too
    offset = rng.normal(0, 1, 2)
    theta = np.cumsum(q)[link]
    rot = np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])

    def attached(qq: np.ndarray) -> np.ndarray:
        th = np.cumsum(qq)[link]
        r = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
        return point(qq) + r @ rot.T @ offset

    p = point(q) + offset
    numeric = central_difference(attached, q)
    np.testing.assert_allclose(arm.jacobian_at(q, link, p), numeric, atol=1e-6)


def test_base_translates_every_joint_and_segment() -> None:
    rng = np.random.default_rng(4)
    q = rng.uniform(-3, 3, (7, 4))
    lengths = (3.0, 2.0, 1.5, 1.0)
    moved, plain = PlanarArm(lengths, base=(2.5, -1.0)), PlanarArm(lengths)
    np.testing.assert_allclose(moved.fk(q), plain.fk(q) + np.array([2.5, -1.0]), atol=1e-12)
    ax, ay, bx, by = moved.segment_xy(q)
    a, b = moved.segments(q)
    np.testing.assert_allclose(np.stack((ax, ay), -1), a, atol=1e-12)
    np.testing.assert_allclose(np.stack((bx, by), -1), b, atol=1e-12)
    np.testing.assert_allclose(a[..., 0, :], np.broadcast_to([2.5, -1.0], (7, 2)))


def test_ik_with_a_base_and_a_limited_base_joint() -> None:
    arm = PlanarArm((10.0, 7.0), base=(1.0, 2.0), joint_limits=((0.0, 2 * np.pi), None))
    q = np.array([4.0, 1.2])  # joint 0 beyond pi: only its limits' turn reads it back
    back = arm.ik(arm.end_effector(q), elbow="up")
    np.testing.assert_allclose(back, q, atol=1e-9)
    assert arm.within_limits(back)


def test_link_radii_one_or_per_link() -> None:
    arm = PlanarArm((3.0, 2.0, 1.0), link_radius=(0.3, 0.2, 0.1))
    np.testing.assert_array_equal(arm.link_radii, [0.3, 0.2, 0.1])
    assert arm.link_radius == 0.3 and not arm.uniform_radius
    uniform = PlanarArm((3.0, 2.0), link_radius=0.25)
    np.testing.assert_array_equal(uniform.link_radii, [0.25, 0.25])
    assert uniform.uniform_radius
    with pytest.raises(ValueError):
        arm.link_radii[0] = 1.0  # read-only


def test_limits_properties_within_and_clip() -> None:
    arm = PlanarArm((3.0, 2.0, 1.0), joint_limits=((-1.0, 1.0), None, (0.0, 2.0)))
    np.testing.assert_array_equal(arm.lower, [-1.0, -np.inf, 0.0])
    np.testing.assert_array_equal(arm.upper, [1.0, np.inf, 2.0])
    np.testing.assert_array_equal(arm.limited, [True, False, True])
    assert arm.joint_limits == ((-1.0, 1.0), None, (0.0, 2.0))
    q = np.array([[0.0, 50.0, 1.0], [1.0, -9.0, 2.0], [1.0001, 0.0, 1.0], [0.0, 0.0, -1e-12]])
    np.testing.assert_array_equal(arm.within_limits(q), [True, True, False, False])
    np.testing.assert_array_equal(arm.clip(q)[2:], [[1.0, 0.0, 1.0], [0.0, 0.0, 0.0]])
    assert not arm.within_limits([np.nan, 0.0, 1.0])
    assert PlanarArm((1.0, 1.0)).within_limits([1e5, -1e5]) and not PlanarArm().has_limits
    with pytest.raises(InputError, match="joint 2 is -1"):
        arm.check_within_limits([0.0, 0.0, -1.0], "goal")


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"link_radius": -0.1}, "link_radius"),
        ({"link_radius": (0.1, -0.1)}, "link_radius"),
        ({"link_radius": (0.1, 0.1, 0.1)}, "link_radius must have shape"),
        ({"link_radius": float("nan")}, "link_radius"),
        ({"joint_limits": ((0.0, 1.0),)}, "one entry per joint"),
        ({"joint_limits": ((1.0, 0.0), None)}, "lo < hi"),
        ({"joint_limits": ((1.0, 1.0), None)}, "lo < hi"),
        ({"joint_limits": ((0.0, np.inf), None)}, "finite"),
        ({"joint_limits": ((0.0, 1.0, 2.0), None)}, "shape"),
        ({"joint_limits": "wide"}, "joint_limits"),
        ({"joint_limits": (("a", 1.0), None)}, "numeric"),
        ({"base": (0.0,)}, "base"),
        ({"base": (0.0, np.nan)}, "base"),
        ({"self_collision": "yes"}, "self_collision"),
    ],
)
def test_arm_validation_errors(kwargs: dict, match: str) -> None:
    with pytest.raises(InputError, match=match):
        PlanarArm((10.0, 7.0), **kwargs)


def test_self_pairs_are_the_non_adjacent_links() -> None:
    arm = PlanarArm((1.0,) * 5, self_collision=True)
    expected = [(i, j) for i in range(5) for j in range(5) if j >= i + 2]
    assert [tuple(p) for p in arm.self_pairs.tolist()] == expected
    assert PlanarArm((1.0, 1.0), self_collision=True).self_pairs.shape == (0, 2)
    assert PlanarArm((1.0,) * 4).self_pairs.shape == (0, 2)


def test_cache_key_tells_arms_apart() -> None:
    base = PlanarArm((3.0, 2.0, 1.0))
    variants = [
        PlanarArm((3.0, 2.0, 1.0), link_radius=0.1),
        PlanarArm((3.0, 2.0, 1.0), link_radius=(0.0, 0.0, 0.1)),
        PlanarArm((3.0, 2.0, 1.0), base=(0.0, 1.0)),
        PlanarArm((3.0, 2.0, 1.0), joint_limits=(None, (-1.0, 1.0), None)),
        PlanarArm((3.0, 2.0, 1.0), self_collision=True),
    ]
    keys = {base.cache_key, *(v.cache_key for v in variants)}
    assert len(keys) == 6
    assert PlanarArm((3.0, 2.0, 1.0)).cache_key == base.cache_key


def test_presets_are_reach_comparable_and_valid() -> None:
    from elastic.geometry.arm import PRESETS

    assert set(PRESETS) >= {"paper", "3link", "5link", "7link"}
    paper = PRESETS["paper"]
    np.testing.assert_array_equal(paper.lengths, [10.0, 7.0])
    assert paper.link_radius == 0.0 and not paper.has_limits and not paper.self_collision
    for name, n in (("3link", 3), ("5link", 5), ("7link", 7)):
        arm = PRESETS[name]
        assert arm.n == n and arm.reach[0] == pytest.approx(17.0)
        assert arm.has_limits and arm.self_collision and arm.self_pairs.size
        assert np.all(arm.upper - arm.lower > np.pi)  # every joint has room to move
        np.testing.assert_allclose((arm.lower[0], arm.upper[0]), (-np.pi, np.pi))
        np.testing.assert_allclose(arm.lower[1:], -2.6)
        np.testing.assert_allclose(arm.upper[1:], 2.6)
        radii = arm.link_radii
        assert radii[0] == pytest.approx(0.2) and radii[-1] == pytest.approx(0.1)
        assert np.all(np.diff(radii) < 0)  # tapering toward the end effector
