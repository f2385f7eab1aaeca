"""The compiled 2-link Bezier planner against its numpy reference, and its certificate against
certify_path: the same plans (stage, obstacles, k, rows to rounding), the same verdicts, and a
compiled certificate that never passes a path certify_path rejects."""

from __future__ import annotations

import numpy as np
import pytest

from bezier import paper, plan_compiled
from bezier.candidates import BezierPlan
from bezier.planner import BezierPlanner
from elastic import jit
from elastic.errors import ElasticError
from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Circle, Polygon, Scene
from elastic.planners.certify import certify_path

pytestmark = pytest.mark.skipif(not jit.compiled(), reason="the compiled kernels are off")


def _scenes() -> list[Scene]:
    rng = np.random.default_rng(7)
    out = list(paper.SCENARIOS.values())
    for i in range(14):
        obs: list = [
            Circle(rng.uniform(-15, 15, 2), rng.uniform(0.3, 3.0))
            for _ in range(rng.integers(1, 6))
        ]
        if i % 3 == 0:
            c = rng.uniform(-12, 12, 2)
            obs.append(Polygon(c + np.array([(0.0, 0.0), (2.0, 0.0), (1.0, 1.5)])))
        out.append(Scene(obs))
    return out


def _plan(planner: BezierPlanner, start: np.ndarray, goal: np.ndarray, scene: Scene) -> object:
    try:
        return planner.plan_detailed(start, goal, scene)
    except ElasticError as exc:
        return (type(exc).__name__, str(exc))


@pytest.mark.parametrize("variant", ["improved", "paper"])
def test_compiled_plans_are_the_reference_plans(variant: str) -> None:
    rng = np.random.default_rng(3)
    compared = 0
    for scene in _scenes():
        for res, margin in ((1.0, 0.0), (4.0, 0.2)):
            start, goal = np.array(paper.PARK), np.array(paper.GOAL)
            if compared % 2:
                start = rng.uniform(-np.pi, np.pi, 2)
                goal = start + rng.uniform(-2.0, 2.0, 2)
            planner = BezierPlanner(paper.ARM, res, variant=variant, margin=margin)
            fast = _plan(planner, start, goal, scene)
            with jit.reference_only():
                ref = _plan(planner, start, goal, scene)
            compared += 1
            if not isinstance(ref, BezierPlan):
                assert fast == ref
                continue
            assert isinstance(fast, BezierPlan), fast
            assert (fast.stage, fast.space, fast.obstacles) == (ref.stage, ref.space, ref.obstacles)
            np.testing.assert_allclose(fast.k, ref.k, rtol=1e-12)
            q, q_ref = fast.trajectory.configs, ref.trajectory.configs
            assert q.shape == q_ref.shape
            np.testing.assert_allclose(q, q_ref, atol=1e-9)
            np.testing.assert_array_equal(q[0], start)
            np.testing.assert_array_equal(q[-1], goal)
            assert np.abs(np.diff(q, axis=0)).max() <= np.radians(res)
            assert certify_path(paper.ARM, scene, q, margin=margin).ok
    assert compared == 2 * len(_scenes())


def test_the_paper_scenes_are_planned_by_the_compiled_stage() -> None:
    """The benchmark's scenes are settled by the compiled paper stage (the numpy flow is not
    reached)."""
    from bezier import paper_compiled

    for scene in paper.SCENARIOS.values():
        got = paper_compiled.paper_plan(
            paper.ARM, np.radians(2.0), 0.0, np.array(paper.PARK), np.array(paper.GOAL), scene,
            (0.5, 1.0, 4.0),
        )  # fmt: skip
        assert got is not None and got.stage == "paper"


def _random_path(rng: np.random.Generator, rows: int) -> np.ndarray:
    q0 = rng.uniform(-np.pi, np.pi, 2)
    steps = rng.normal(0.0, rng.choice([0.02, 0.1, 0.3, 1.5]), (rows - 1, 2))  # 1.5: deep bisection
    return np.vstack((q0, q0 + np.cumsum(steps, axis=0)))


def test_compiled_certificate_agrees_with_certify_path() -> None:
    from bezier import _kernels_certify

    arm = PlanarArm((10.0, 7.0), link_radius=0.3)
    rng = np.random.default_rng(11)
    seen = {"ok": 0, "bad": 0}
    for scene in _scenes():
        packed = _kernels_certify.unpack(*plan_compiled.static_scene(scene.kernel(arm)))
        for _ in range(12):
            q = np.ascontiguousarray(_random_path(rng, int(rng.integers(1, 30))))
            margin = float(rng.choice([0.0, 0.5]))
            rho = np.empty(len(q))
            got = _kernels_certify.certify(
                q, len(q), rho, arm.reach.copy(), margin, packed, 10, -1, 0
            )
            ref = certify_path(arm, scene, q, margin=margin)
            if got < 0:  # conservative: what passes here passes there
                assert ref.ok
            assert (got < 0, max(got, -1)) == (ref.ok, ref.bad_segment)
            np.testing.assert_allclose(rho + margin, ref.clearance, rtol=0, atol=1e-12)
            seen["ok" if ref.ok else "bad"] += 1
    assert min(seen.values()) > 20, seen


def test_compiled_certificate_of_one_obstacle() -> None:
    """``only`` restricts the scene to one obstacle: the verdict of certify_path against a
    scene holding that obstacle alone (what the obstacle reduction asks)."""
    from bezier import _kernels_certify

    arm = paper.ARM
    rng = np.random.default_rng(5)
    for scene in _scenes()[4:10]:
        packed = _kernels_certify.unpack(*plan_compiled.static_scene(scene.kernel(arm)))
        for i, obstacle in enumerate(scene.obstacles):
            q = np.ascontiguousarray(_random_path(rng, 12))
            rho = np.empty(len(q))
            got = _kernels_certify.certify(q, len(q), rho, arm.reach.copy(), 0.0, packed, 10, i, 0)
            ref = certify_path(arm, Scene([obstacle]), q)
            assert (got < 0, max(got, -1)) == (ref.ok, ref.bad_segment)


def test_not_eligible_arms_take_the_reference() -> None:
    kernel = paper.SCENARIOS["1a"].kernel(paper.ARM)
    assert plan_compiled.eligible(paper.ARM, kernel)
    limited = PlanarArm((10.0, 7.0), joint_limits=[(-3.0, 3.0), (-3.0, 3.0)])
    assert not plan_compiled.eligible(limited, paper.SCENARIOS["1a"].kernel(limited))
    three = PlanarArm((6.0, 5.0, 4.0))
    assert not plan_compiled.eligible(three, paper.SCENARIOS["1a"].kernel(three))
    with jit.reference_only():
        assert not plan_compiled.eligible(paper.ARM, kernel)
