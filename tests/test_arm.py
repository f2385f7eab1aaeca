"""Tests of elastic.arm: known answers, finite-difference Jacobians, ik/fk round trips, errors."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bezier.paper import PARK
from elastic.arm import PlanarArm
from elastic.errors import InputError, UnknownOptionError, UnreachableError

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
