"""Tests of elastic.planners.certify: soundness against the dense oracle, rejection, margin, motion,
nan."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from elastic.geometry.arm import PlanarArm
from elastic.geometry.primitives import polygon_is_convex
from elastic.geometry.scene import Circle, Polygon, Scene
from elastic.planners.certify import bubble_bound, certify_motion, certify_path
from elastic.strip.bubbles import segment_bounds
from tests.nan_scene import NaNClearanceSceneDouble
from tests.oracle import first_collision, min_clearance_dense, path_collides

N_CASES = 40


def random_scene(rng: np.random.Generator, moving: bool) -> Scene:
    """3-5 circles and convex polygons in the arm's workspace, optionally with velocities."""
    obstacles: list[Circle | Polygon] = []
    while len(obstacles) < int(rng.integers(3, 6)):
        r, ang = rng.uniform(4.0, 16.0), rng.uniform(-np.pi, np.pi)
        c = r * np.array([np.cos(ang), np.sin(ang)])
        v = rng.uniform(-2.0, 2.0, 2) if moving else np.zeros(2)
        if rng.random() < 0.5:
            obstacles.append(Circle(c, rng.uniform(0.4, 2.0), v))
        else:
            pts = c + rng.normal(size=(6, 2)) * rng.uniform(0.3, 1.5, 2)
            verts = pts[ConvexHull(pts).vertices]
            if polygon_is_convex(verts):
                obstacles.append(Polygon(verts, v))
    return Scene(obstacles)


def random_path(rng: np.random.Generator, n: int) -> np.ndarray:
    """A short random walk in joint space: 2-6 rows, steps up to ~0.4 rad per joint."""
    rows = int(rng.integers(2, 7))
    start = rng.uniform(-np.pi, np.pi, n)
    return start + np.cumsum(np.vstack((np.zeros(n), rng.normal(0, 0.25, (rows - 1, n)))), 0)


@pytest.mark.parametrize(
    ("lengths", "link_radius"), [((10.0, 7.0), 0.0), ((10.0, 7.0), 0.3), ((7.0, 6.0, 4.0), 0.2)]
)
def test_certified_paths_never_collide_per_oracle(
    lengths: tuple[float, ...], link_radius: float
) -> None:
    arm = PlanarArm(lengths, link_radius)
    rng = np.random.default_rng(100 + len(lengths))
    counts = {"ok": 0, "rejected_colliding": 0, "rejected": 0}
    for _ in range(N_CASES):
        scene = random_scene(rng, moving=False)
        q = random_path(rng, arm.n)
        cert = certify_path(arm, scene, q)
        hit = first_collision(arm, scene, q)
        if cert.ok:
            assert hit is None, f"certified path collides at {hit}"
            assert cert.bad_segment == -1
            counts["ok"] += 1
        else:
            counts["rejected"] += 1
            if hit is not None:
                counts["rejected_colliding"] += 1
                assert cert.bad_segment <= hit.segment
    assert counts["ok"] >= 5 and counts["rejected_colliding"] >= 5, counts


def test_clearly_free_paths_are_certified() -> None:
    """Completeness at depth 10: a path whose dense clearance exceeds the sampling error passes."""
    arm = PlanarArm((10.0, 7.0), 0.1)
    rng = np.random.default_rng(7)
    checked = 0
    for _ in range(N_CASES):
        scene = random_scene(rng, moving=False)
        q = random_path(rng, 2)
        # Oracle error: point_step / 2 + reach * joint_step / 2 < 0.1, so true clearance > 0.1.
        if min_clearance_dense(arm, scene, q) > 0.2:
            checked += 1
            assert certify_path(arm, scene, q).ok
    assert checked >= 5


def test_path_through_obstacle_is_rejected() -> None:
    arm = PlanarArm((10.0, 7.0))
    # The arm sweeps straight from pointing along +x to pointing along +y; a disc at 45 degrees.
    scene = Scene([Circle((8.0, 8.0), 1.0)])
    q = np.array([[0.0, 0.0], [np.pi / 2, 0.0]])
    assert np.all(scene.clearance(arm, q) > 0)  # both rows are free
    assert path_collides(arm, scene, q)
    cert = certify_path(arm, scene, q)
    assert not cert.ok and cert.bad_segment == 0
    # The same sweep preceded by a free segment: the bad one is segment 1.
    q3 = np.array([[-0.5, 0.0], [0.0, 0.0], [np.pi / 2, 0.0]])
    cert3 = certify_path(arm, scene, q3)
    assert not cert3.ok and cert3.bad_segment == 1
    # Through a polygon as well.
    square = Scene([Polygon([(7.0, 7.0), (9.0, 7.0), (9.0, 9.0), (7.0, 9.0)])])
    assert not certify_path(arm, square, q).ok


def test_row_in_collision_is_rejected_and_reported() -> None:
    arm = PlanarArm((10.0, 7.0))
    scene = Scene([Circle((17.0, 0.0), 0.5)])
    q = np.array([[1.0, 0.0], [0.5, 0.0], [0.0, 0.0], [-0.5, 0.0]])
    cert = certify_path(arm, scene, q)
    assert not cert.ok and cert.bad_segment == 1  # row 2 is inside: segment 1 ends there
    np.testing.assert_allclose(cert.clearance, scene.clearance(arm, q))
    single = certify_path(arm, scene, q[2:3])
    assert not single.ok and single.bad_segment == 0
    free = certify_path(arm, scene, q[:1])
    assert free.ok and free.bad_segment == -1


def test_certificate_fields() -> None:
    arm = PlanarArm((10.0, 7.0))
    rng = np.random.default_rng(3)
    scene = random_scene(rng, moving=False)
    q = random_path(rng, 2)
    cert = certify_path(arm, scene, q)
    np.testing.assert_allclose(cert.clearance, scene.clearance(arm, q))
    assert cert.min_clearance <= cert.clearance.min() + 1e-12
    empty = certify_path(arm, Scene(), q)
    assert empty.ok and np.isinf(empty.min_clearance)


@pytest.mark.parametrize("margin", [0.25, 1.0])
def test_margin_respected(margin: float) -> None:
    arm = PlanarArm((10.0, 7.0), 0.1)
    rng = np.random.default_rng(int(margin * 100))
    ok = 0
    for _ in range(N_CASES):
        scene = random_scene(rng, moving=False)
        q = random_path(rng, 2)
        cert = certify_path(arm, scene, q, margin=margin)
        if cert.ok:
            ok += 1
            # The oracle's sampled clearance never under-estimates the true clearance.
            assert min_clearance_dense(arm, scene, q) >= margin - 1e-9
            assert certify_path(arm, scene, q).ok  # a smaller margin is implied
    assert ok >= 5


def test_margin_rejects_a_path_closer_than_margin() -> None:
    arm = PlanarArm((10.0, 7.0))
    scene = Scene([Circle((0.0, 18.0), 0.5)])  # 0.5 from the tip when pointing up
    q = np.array([[np.pi / 2 - 0.3, 0.0], [np.pi / 2 + 0.3, 0.0]])
    assert certify_path(arm, scene, q, margin=0.4).ok
    assert not certify_path(arm, scene, q, margin=0.6).ok


@pytest.mark.parametrize("link_radius", [0.0, 0.25])
def test_moving_obstacles_certified_paths_never_collide(link_radius: float) -> None:
    arm = PlanarArm((10.0, 7.0), link_radius)
    rng = np.random.default_rng(55)
    ok = rejected_colliding = 0
    for _ in range(N_CASES):
        scene = random_scene(rng, moving=True)
        q = random_path(rng, 2)
        times = np.cumsum(np.append(0.0, rng.uniform(0.1, 0.8, len(q) - 1)))
        cert = certify_path(arm, scene, q, times)
        hit = first_collision(arm, scene, q, times)
        if cert.ok:
            ok += 1
            assert hit is None, f"certified moving-scene path collides at {hit}"
        elif hit is not None:
            rejected_colliding += 1
    assert ok >= 5 and rejected_colliding >= 5


def test_moving_obstacle_sweeping_through_a_still_arm_is_rejected() -> None:
    arm = PlanarArm((10.0, 7.0))
    q = np.array([[0.0, 0.0], [0.0, 0.0]])  # the arm does not move
    scene = Scene([Circle((8.0, 3.0), 1.0, velocity=(0.0, -3.0))])  # crosses the arm at t = 1
    times = np.array([0.0, 2.0])
    assert np.all(scene.clearance(arm, q, times) > 0)  # free at both ends
    assert path_collides(arm, scene, q, times)
    assert not certify_path(arm, scene, q, times).ok
    assert certify_path(arm, scene, q).ok  # statically free


def test_bubble_bound_bounds_point_motion() -> None:
    """No arm point moves farther than sum_k R_k |dq_k| along a straight joint segment."""
    arm = PlanarArm((7.0, 6.0, 4.0))
    rng = np.random.default_rng(9)
    s = np.linspace(0.0, 1.0, 21)
    for _ in range(50):
        qa = rng.uniform(-np.pi, np.pi, 3)
        dq = rng.normal(0, 0.5, 3)
        path = qa + np.linspace(0.0, 1.0, 200)[:, None] * dq
        joints = arm.fk(path)  # (200, 4, 2)
        pts = joints[:, :-1, None, :] + s[:, None] * (
            joints[:, 1:, None, :] - joints[:, :-1, None, :]
        )
        travel = np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=-1), axis=0)  # arc lengths
        assert np.all(travel <= bubble_bound(arm, dq) + 1e-9)


@pytest.mark.parametrize(
    ("configs", "kwargs"),
    [
        (np.zeros((3, 3)), {}),
        (np.zeros((0, 2)), {}),
        (np.array([[0.0, np.nan]]), {}),
        (np.zeros((3, 2)), {"times": np.zeros(2)}),
        (np.zeros((3, 2)), {"margin": -0.1}),
        (np.zeros((3, 2)), {"max_depth": -1}),
    ],
)
def test_bad_input_raises_input_error(configs, kwargs):
    from elastic.errors import InputError

    arm = PlanarArm((10.0, 7.0))
    with pytest.raises(InputError):
        certify_path(arm, Scene([Circle((30.0, 0.0), 1.0)]), configs, **kwargs)


# ----------------------------------------------------------------------------- the single motion
ARM2 = PlanarArm((10.0, 7.0))
PARK = np.array([np.pi / 2, np.pi / 4])
GOAL = np.array([3 * np.pi / 4, np.pi / 2])


def test_certify_motion_against_the_oracle() -> None:
    """Certified motions are free for any obstacle motion at speed <= v_max (brute force)."""
    rng = np.random.default_rng(7)
    certified = 0
    for _ in range(120):
        qa = rng.uniform(-np.pi, np.pi, 2)
        qb = qa + rng.uniform(-0.08, 0.08, 2)
        c = rng.uniform(-15, 15, 2)
        v = rng.normal(size=2)
        v *= rng.uniform(0.5, 3.0) / np.linalg.norm(v)
        scene = Scene([Circle(c, rng.uniform(0.5, 3.0), v)])
        dt = 0.05
        if not certify_motion(ARM2, scene, qa, qb, dt):
            continue
        certified += 1
        speed = float(np.linalg.norm(v))
        for ang in np.linspace(0, 2 * np.pi, 8, endpoint=False):  # any direction, same speed
            w = speed * np.array([np.cos(ang), np.sin(ang)])
            other = Scene([Circle(c, scene.obstacles[0].radius, w)])
            assert min_clearance_dense(ARM2, other, [qa, qb], [0.0, dt]) > -1e-9
    assert certified > 30
    # A motion ending inside an obstacle is refused; so is one from inside.
    scene = Scene([Circle(ARM2.end_effector(GOAL), 0.5)])
    assert not certify_motion(ARM2, scene, PARK, GOAL, 1.0)
    assert not certify_motion(ARM2, scene, GOAL, GOAL, 0.01)


def test_certify_motion_shortcut_agrees_with_the_measured_test() -> None:
    """With rho_a given, the no-geometry shortcut never certifies what the full test refuses."""
    rng = np.random.default_rng(11)
    scene = Scene([Circle((-9.0, 9.0), 1.0, (0.5, -0.5)), Circle((4.0, 12.0), 1.5)])
    agree = 0
    for _ in range(60):
        qa = PARK + rng.normal(0.0, 0.3, 2)
        qb = qa + rng.uniform(-0.05, 0.05, 2)
        rho_a = float(scene.clearance(ARM2, qa))
        full = certify_motion(ARM2, scene, qa, qb, 0.05)
        assert certify_motion(ARM2, scene, qa, qb, 0.05, rho_a=rho_a) == full
        agree += full
    assert agree > 10


# ------------------------------------------------------------------------- one bubble bound
def test_the_bubble_bound_is_one_function() -> None:
    """The strip's segment bound is bubble_bound plus the obstacles' travel."""
    rng = np.random.default_rng(4)
    a, b = rng.normal(size=(5, 2)), rng.normal(size=(5, 2))
    dt = rng.normal(size=5)
    np.testing.assert_array_equal(
        segment_bounds(ARM2, a, b, dt, 2.0), bubble_bound(ARM2, b - a) + 2.0 * np.abs(dt)
    )


# ----------------------------------------------------------------------------- nan fails closed
def _far_scene() -> NaNClearanceSceneDouble:
    """One real disc far from the arm; the double makes every clearance nan."""
    return NaNClearanceSceneDouble([Circle((40.0, 0.0), 1.0)])


def test_nan_clearance_fails_the_path_certificate() -> None:
    """A nan clearance at the rows, or only at a bisection midpoint, is a collision."""
    q = np.array([PARK, GOAL])
    assert certify_path(ARM2, Scene([Circle((40.0, 0.0), 1.0)]), q).ok  # really free
    everywhere = certify_path(ARM2, _far_scene(), q)
    assert not everywhere.ok and everywhere.bad_segment == 0
    assert not certify_path(ARM2, _far_scene(), q[:1]).ok
    assert not certify_path(ARM2, _far_scene(), q, [0.0, 1.0]).ok

    def off_the_rows(x: np.ndarray) -> np.ndarray:
        at_row = np.isclose(x, PARK).all(-1) | np.isclose(x, GOAL).all(-1)
        return ~at_row

    # Rows far from the disc but a long segment: the bound forces bisection onto the nan.
    scene = NaNClearanceSceneDouble([Circle((0.0, 19.0), 1.0)], off_the_rows)
    assert np.isfinite(scene.clearance(ARM2, q)).all()
    cert = certify_path(ARM2, scene, q)
    assert not cert.ok and cert.bad_segment == 0


def test_nan_clearance_fails_the_motion_certificate() -> None:
    scene = _far_scene()
    assert certify_motion(ARM2, Scene([Circle((40.0, 0.0), 1.0)]), PARK, PARK + 0.01, 0.1)
    assert not certify_motion(ARM2, scene, PARK, PARK + 0.01, 0.1)
    assert not certify_motion(ARM2, scene, PARK, PARK, 0.1)
    assert not certify_motion(
        ARM2, Scene([Circle((40.0, 0.0), 1.0)]), PARK, PARK, 0.1, rho_a=np.nan
    )

    def only_ahead(x: np.ndarray) -> np.ndarray:
        return ~np.isclose(x, PARK).all(-1) & ~np.isclose(x, GOAL).all(-1)

    # Clear ends, nan between them: the bisection must not certify.
    mid = NaNClearanceSceneDouble([Circle((0.0, 19.0), 1.0)], only_ahead)
    assert not certify_motion(ARM2, mid, PARK, GOAL, 1.0)


def test_given_end_clearances_give_the_measured_verdicts() -> None:
    """``rho_b`` (certify_motion) and ``clearance`` (certify_path) measured beforehand, as one
    batched call gives them, change no verdict; a nan given fails."""
    rng = np.random.default_rng(13)
    agree = 0
    for _ in range(60):
        scene = random_scene(rng, moving=True)
        qa = rng.uniform(-np.pi, np.pi, 2)
        qb = qa + rng.uniform(-0.05, 0.05, 2)
        rho = scene.clearance(ARM2, np.stack((qa, qb)))
        full = certify_motion(ARM2, scene, qa, qb, 0.05, rho_a=float(rho[0]))
        assert certify_motion(ARM2, scene, qa, qb, 0.05, rho_a=float(rho[0]),
                              rho_b=float(rho[1])) == full  # fmt: skip
        path = np.stack((qa, qb))
        rows = scene.clearance(ARM2, path, [0.0, 0.05])
        given = certify_path(ARM2, scene, path, [0.0, 0.05], clearance=rows)
        measured = certify_path(ARM2, scene, path, [0.0, 0.05])
        assert given[:3] == measured[:3] and np.array_equal(given.clearance, measured.clearance)
        agree += full
    assert agree > 10
    far = Scene([Circle((40.0, 0.0), 1.0)])
    assert certify_motion(ARM2, far, PARK, PARK + 0.3, 0.1, rho_a=1.0)  # measured: free
    assert not certify_motion(ARM2, far, PARK, PARK + 0.3, 0.1, rho_a=1.0, rho_b=np.nan)
    q = np.array([PARK, GOAL])
    assert not certify_path(ARM2, far, q, clearance=np.array([20.0, np.nan])).ok
