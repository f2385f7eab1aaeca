"""The continuation check (elastic.spacetime.check): soundness against an independent dense
check, the compiled kernel against the numpy reference, NaN as collision."""

from __future__ import annotations

import math

import numpy as np
import pytest

from elastic import Circle, InputError, PlanarArm, Polygon, Scene, jit
from elastic.geometry.arm import PRESETS
from elastic.spacetime import Margin, TimedMotion, certify_continuation
from elastic.spacetime.check import ContinuationChecker
from tests.nan_scene import NaNClearanceSceneDouble
from tests.spacetime_dense import dense_margin

PAPER = PlanarArm((10.0, 7.0), link_radius=0.2)
TRI = np.array([(0.0, 0.0), (3.0, 0.0), (1.0, 2.0)])


def random_scene(rng: np.random.Generator, polygons: bool = True) -> Scene:
    """3-5 obstacles across the workspace: discs at constant velocity or along a path, and
    (optionally) triangles."""
    obs: list[Circle | Polygon] = []
    for _ in range(int(rng.integers(3, 6))):
        r, a = rng.uniform(5.0, 15.0), rng.uniform(-np.pi, np.pi)
        c = r * np.array([np.cos(a), np.sin(a)])
        kind = rng.integers(0, 3 if polygons else 2)
        if kind == 0:
            obs.append(Circle(c, rng.uniform(0.5, 1.5), rng.normal(0, 1.5, 2)))
        elif kind == 1:
            knots = c + np.cumsum(rng.normal(0, 1.5, (2, 2)), axis=0)
            obs.append(Circle(c, rng.uniform(0.5, 1.5), path=([0.7, 1.5], knots)))
        else:
            obs.append(Polygon(TRI * rng.uniform(0.5, 1.2) + c, rng.normal(0, 1.0, 2)))
    return Scene(obs)


def random_motion(
    rng: np.random.Generator, n: int, rows: int = 40, gap: tuple[float, float] = (0.02, 0.05)
) -> TimedMotion:
    """A random walk at about 1 rad/s, rows ``gap`` s apart."""
    dt = rng.uniform(*gap, rows - 1)
    steps = rng.normal(0, 1.0, (rows - 1, n)) * dt[:, None]
    q0 = rng.uniform(-np.pi, np.pi, n)
    return TimedMotion(np.concatenate(([0.0], np.cumsum(dt))),
                       q0 + np.vstack((np.zeros(n), np.cumsum(steps, axis=0))))  # fmt: skip


@pytest.mark.parametrize("arm", [PAPER, PRESETS["3link"]], ids=["paper", "3link"])
def test_certified_motions_are_clear_under_an_independent_dense_check(arm: PlanarArm) -> None:
    rng = np.random.default_rng(7 + arm.n)
    verdicts = {True: 0, False: 0}
    for _ in range(6):
        scene = random_scene(rng)
        motion = random_motion(rng, arm.n, rows=20)
        if arm.has_limits:
            motion = TimedMotion(motion.times, arm.clip(motion.configs))
        res = certify_continuation(arm, scene, motion, Margin())
        worst, when = dense_margin(arm, scene, motion.times, motion.configs)
        verdicts[res.ok] += 1
        if res.ok:
            assert worst > 0, f"certified, but the dense check finds {worst:.4g} at {when:.3f} s"
            assert res.first_bad_time == math.inf
        else:  # certified on [0, first_bad_time]
            ok_part = motion.times <= res.first_bad_time
            if ok_part.sum() > 1 and res.first_bad_time > 0:
                early, _ = dense_margin(arm, scene, motion.times[ok_part], motion.configs[ok_part])
                assert early > 0
        if worst <= 0:
            assert not res.ok
    assert verdicts[True] and verdicts[False]  # both kinds of case were exercised


def test_between_rows_hits_are_found_and_near_misses_stay_sound() -> None:
    """Two clear rows 0.4 s apart and a moving disc placed near where the arm is midway: on the
    swept point (a hit only the bisection can find) or up to 1.5 off it (near misses)."""
    rng = np.random.default_rng(11)
    found = certified = 0
    for _ in range(30):
        qa = rng.uniform(-np.pi, np.pi, 2)
        qb = qa + rng.uniform(-0.5, 0.5, 2)
        motion = TimedMotion(np.array([0.0, 0.4]), np.stack((qa, qb)))
        s = rng.uniform(0.3, 1.0)  # a point along link 2 at the midway configuration
        joints = PAPER.fk(0.5 * (qa + qb))
        point = joints[1] + s * (joints[2] - joints[1])
        side = rng.normal(size=2)
        point = point + rng.choice([0.0, rng.uniform(0.6, 1.5)]) * side / np.hypot(*side)
        velocity = rng.normal(0, 1.0, 2)
        scene = Scene([Circle(point - 0.2 * velocity, 0.4, velocity)])
        res = certify_continuation(PAPER, scene, motion)
        worst, when = dense_margin(PAPER, scene, motion.times, motion.configs, step=2e-3)
        if res.ok:
            certified += 1
            assert worst > 0, f"certified, but the dense check finds {worst:.4g} at {when:.3f} s"
        if worst <= 0:
            assert not res.ok
            found += res.min_margin > 0  # the rows were clear
    assert found >= 3 and certified >= 3


@pytest.mark.skipif(not jit.available(), reason="numba is not installed")
@pytest.mark.parametrize("seed", range(6))
def test_compiled_and_numpy_checks_agree(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    arm = [PAPER, PRESETS["3link"], PlanarArm((9.0, 5.0, 3.0), link_radius=0.1)][seed % 3]
    for _ in range(6):
        scene = random_scene(rng, polygons=seed % 2 == 0)
        motion = random_motion(rng, arm.n, rows=int(rng.integers(1, 60)))
        margin = Margin(epsilon=rng.uniform(0, 0.2), accel=rng.choice([0.5, 2.0, math.inf]))
        fast = certify_continuation(arm, scene, motion, margin, max_depth=8)
        with jit.reference_only():
            ref = certify_continuation(arm, scene, motion, margin, max_depth=8)
        assert fast.ok == ref.ok and fast.first_bad_time == ref.first_bad_time
        assert fast.min_margin == pytest.approx(ref.min_margin, abs=1e-10)


@pytest.mark.skipif(not jit.available(), reason="numba is not installed")
@pytest.mark.parametrize("seed", range(4))
def test_the_verdict_stopping_early_is_the_full_checks(seed: int) -> None:
    """ContinuationChecker.verdict: ``ok`` and ``first_bad_time`` bit for bit those of
    ``check``; ``min_margin`` exactly when ok, else a least over fewer rows (never below)."""
    rng = np.random.default_rng(300 + seed)
    arm = [PAPER, PRESETS["3link"]][seed % 2]
    failed = passed = 0
    for _ in range(25):
        scene = random_scene(rng, polygons=seed < 2)
        motion = random_motion(rng, arm.n, rows=int(rng.integers(1, 40)))
        margin = Margin(epsilon=rng.uniform(0, 0.2), accel=rng.choice([0.5, 2.0, math.inf]))
        checker = ContinuationChecker(arm, scene, margin, 8)
        full, fast = checker.check(motion), checker.verdict(motion)
        assert fast.ok == full.ok and fast.first_bad_time == full.first_bad_time
        if full.ok:
            assert fast.min_margin == full.min_margin
            passed += 1
        else:
            assert fast.min_margin >= full.min_margin
            failed += 1
    assert failed > 3 and passed > 3
    nan = NaNClearanceSceneDouble([Circle((30.0, 0.0), 1.0)])
    hold = TimedMotion.hold((0.1, 0.2), 0.5, 0.1)
    assert not ContinuationChecker(PAPER, nan).verdict(hold).ok


def test_a_disc_on_the_path_fails_at_its_segment_and_a_known_path_only_needs_epsilon() -> None:
    times = np.linspace(0.0, 1.0, 11)
    motion = TimedMotion(times, np.stack((times, np.zeros(11)), axis=1))  # joint 0: 0 -> 1 rad
    tip = PAPER.end_effector([0.55, 0.0])
    res = certify_continuation(PAPER, Scene([Circle(tip, 0.5)]), motion)
    # the rows miss the disc (it sits between rows 0.5 and 0.6): the bisection finds it
    assert not res.ok and 0.4 <= res.first_bad_time <= 0.5 and res.min_margin > 0
    # a disc far away coming fast: the constant-velocity margin grows, a known path does not
    far = np.array([0.0, -30.0])
    fast = Scene([Circle(far, 1.0, (0.0, 10.0))])
    assert not certify_continuation(PAPER, fast, motion, Margin(accel=math.inf)).ok
    known = Scene([Circle(far, 1.0, path=([1.0], [far + np.array((0.0, 10.0))]))])
    assert certify_continuation(PAPER, known, motion, Margin(accel=math.inf)).ok


def test_nan_is_never_clear() -> None:
    motion = TimedMotion.hold([0.3, 0.2], 1.0, 0.1)
    res = certify_continuation(PAPER, NaNClearanceSceneDouble([Circle((30.0, 0.0), 1.0)]), motion)
    assert not res.ok and res.first_bad_time == 0.0 and math.isnan(res.min_margin)
    bad = Circle.trusted(np.array([np.nan, 0.0]), 1.0, np.zeros(2))  # below Scene's validation
    res = certify_continuation(PAPER, Scene([bad]), motion)
    assert not res.ok and math.isnan(res.min_margin)
    # NaN only between the rows, where the bound sends the bisection (D = 34 > 1.75 + 18.75)
    mid = NaNClearanceSceneDouble(
        [Circle((20.0, 0.0), 1.0)], lambda q: np.abs(q[..., 0] - 1) < 0.01
    )
    line = TimedMotion(np.array([0.0, 2.0]), np.array([[0.0, 0.0], [2.0, 0.0]]))
    assert certify_continuation(PAPER, Scene(mid.obstacles), line).ok
    assert not certify_continuation(PAPER, mid, line).ok


def test_a_joint_limit_fails_the_row_outside_it() -> None:
    arm = PlanarArm((10.0, 7.0), joint_limits=((-1.0, 1.0), None))
    motion = TimedMotion(np.array([0.0, 1.0, 2.0]), np.array([[0.0, 0.0], [0.9, 0.0], [1.2, 0.0]]))
    res = certify_continuation(arm, Scene([]), motion)
    assert not res.ok and res.first_bad_time == 1.0 and res.min_margin == -np.inf


def test_inputs_are_checked() -> None:
    with pytest.raises(InputError):
        certify_continuation(PAPER, Scene([]), TimedMotion.hold([0.0, 0.0, 0.0], 1.0, 0.1))
    with pytest.raises(InputError):
        certify_continuation(PAPER, Scene([]), TimedMotion.hold([0.0, 0.0], 1.0, 0.1), max_depth=-1)
