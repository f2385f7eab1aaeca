"""The strip's task-consistent option (elastic.strip.task_consistent,
StripParams.task_consistent)."""

from __future__ import annotations

import numpy as np
import pytest

from elastic.errors import InputError
from elastic.geometry.arm import PRESETS, PlanarArm
from elastic.geometry.scene import Circle, Scene
from elastic.params import StripParams
from elastic.planners.trajectory import Trajectory
from elastic.strip.elastic_strip import ElasticStrip
from elastic.strip.task_consistent import project_null, pseudo_inverse_apply, task_consistent_force

ARM = PlanarArm((7.0, 6.0, 4.0))
Q0, Q1 = np.array([0.2, 1.4, 1.2]), np.array([1.4, 1.0, 1.4])


def _distance_to_polyline(points: np.ndarray, line: np.ndarray) -> np.ndarray:
    """``(K,)`` each point's distance to the polyline ``line (L, 2)`` (brute force)."""
    a, b = line[:-1], line[1:]
    ab = b - a
    t = np.einsum("kld,ld->kl", points[:, None] - a, ab) / np.einsum("ld,ld->l", ab, ab)
    near = a + np.clip(t, 0, 1)[..., None] * ab
    return np.min(np.linalg.norm(points[:, None] - near, axis=-1), axis=1)


def _run(task: bool, updates: int = 40) -> tuple[ElasticStrip, np.ndarray, list[float]]:
    rows = Q0 + np.linspace(0, 1, 25)[:, None] * (Q1 - Q0)
    path = ARM.end_effector(rows)
    # A disc 0.19 from the straight joint path, beside its second joint halfway.
    scene = Scene([Circle(ARM.fk(0.5 * (Q0 + Q1))[2] + np.array([-1.0, 1.0]), 0.5)])
    strip = ElasticStrip(ARM, Trajectory(rows), StripParams(predict=False, task_consistent=task))
    clear = []
    for _ in range(updates):
        strip.update(scene, Q0, 0.0)
        clear.append(float(strip.clearance.min()))
    return strip, path, clear


def test_task_consistent_strip_keeps_the_end_effector_path_while_clearance_grows() -> None:
    strip, path, clear = _run(True)
    assert clear[-1] > clear[0] + 0.5  # the posture moved away from the obstacle
    assert strip.status.ok
    tips = ARM.end_effector(strip.configs)
    assert np.max(_distance_to_polyline(tips, path)) < 0.02
    # The default strip, same scene: the end effector leaves the path (the test can fail).
    free_strip, _, free_clear = _run(False)
    assert free_clear[-1] > free_clear[0]
    assert np.max(_distance_to_polyline(ARM.end_effector(free_strip.configs), path)) > 0.1


def test_task_force_is_null_space_force_plus_the_task_correction() -> None:
    rng = np.random.default_rng(0)
    q = rng.uniform(-2, 2, (8, 3))
    ref = q + rng.normal(0, 0.05, q.shape)
    force = rng.normal(size=q.shape)
    got = task_consistent_force(ARM, q, force, ref)
    jac = ARM.jacobian(q)
    # J Gamma_task = J J^+ e = e: the end effector moves exactly toward its reference (first order).
    e = ARM.end_effector(ref) - ARM.end_effector(q)
    np.testing.assert_allclose(np.einsum("nxk,nk->nx", jac, got), e, atol=1e-10)
    # The null-space part, by finite differences: the end effector does not move to first order.
    nz = project_null(jac, force)
    for k in range(len(q)):
        eps = 1e-4
        moved = np.linalg.norm(ARM.end_effector(q[k] + eps * nz[k]) - ARM.end_effector(q[k]))
        assert moved / eps < 1e-2 * max(1.0, np.linalg.norm(nz[k]))
    # J^+ is the minimum-norm right inverse: J J^+ e = e and J^+ e in the row space of J.
    pe = pseudo_inverse_apply(jac, e)
    np.testing.assert_allclose(np.einsum("nxk,nk->nx", jac, pe), e, atol=1e-10)
    np.testing.assert_allclose(project_null(jac, pe), 0.0, atol=1e-10)


def test_task_consistent_is_off_by_default_and_validated() -> None:
    assert StripParams().task_consistent is False
    with pytest.raises(InputError):
        StripParams(task_consistent="yes")  # type: ignore[arg-type]


# The 7-link preset, redundant by 5: the end effector sweeps an arc while the arm, bent at
# joint 4 (the end of link 3) back toward the base, turns about its base. A disc just beyond
# that corner, radially outward from the base at the middle of the path, is near a middle
# link and far from the end effector's path (geometry checked in the test).
ARM7 = PRESETS["7link"]
Q7_0 = np.array([0.9, 0.1, 0.1, 0.1, 2.0, 0.6, 0.3])
Q7_1 = np.array([1.5, 0.1, 0.1, 0.1, 2.0, 0.6, 0.3])
DISC_R, DISC_GAP = 0.6, 0.2


def _disc_7link() -> np.ndarray:
    """The disc's centre: ``DISC_GAP`` beyond the corner (joint 4) at the path's middle."""
    corner = ARM7.fk(0.5 * (Q7_0 + Q7_1))[4]
    return corner + corner / np.linalg.norm(corner) * (DISC_R + ARM7.link_radii[3] + DISC_GAP)


def _capsule_gaps(arm: PlanarArm, q: np.ndarray, c: np.ndarray) -> np.ndarray:
    """``(N, n)`` distance from point ``c`` to each link's capsule at each row of ``q`` (brute
    force: 400 samples along each centreline)."""
    a, b = arm.segments(q)
    s = np.linspace(0.0, 1.0, 400)[:, None, None, None]
    pts = a[None] + s * (b - a)[None]  # (S, N, n, 2)
    return np.linalg.norm(pts - c, axis=-1).min(axis=0) - arm.link_radii


def _self_gap(arm: PlanarArm, q: np.ndarray) -> float:
    """Least gap between non-adjacent link capsules over the rows of ``q`` (sampled)."""
    a, b = arm.segments(q)
    s = np.linspace(0.0, 1.0, 60)[:, None, None]
    best = np.inf
    for i, j in arm.self_pairs.tolist():
        pi = a[None, :, i] + s * (b - a)[None, :, i]  # (S, N, 2)
        pj = a[None, :, j] + s * (b - a)[None, :, j]
        d = np.linalg.norm(pi[:, None] - pj[None], axis=-1).min(axis=(0, 1))
        best = min(best, float((d - arm.link_radii[i] - arm.link_radii[j]).min()))
    return best


def _run_7link(task: bool, updates: int = 40) -> np.ndarray:
    rows = Q7_0 + np.linspace(0, 1, 25)[:, None] * (Q7_1 - Q7_0)
    scene = Scene([Circle(_disc_7link(), DISC_R)])
    strip = ElasticStrip(ARM7, Trajectory(rows), StripParams(predict=False, task_consistent=task))
    for _ in range(updates):
        strip.update(scene, Q7_0, 0.0)
    assert strip.status.ok
    return strip.configs


def test_task_consistent_strip_on_the_7link_arm_moves_the_links_and_keeps_the_path() -> None:
    rows = Q7_0 + np.linspace(0, 1, 25)[:, None] * (Q7_1 - Q7_0)
    path = ARM7.end_effector(rows)
    c = _disc_7link()
    # The setup: the plan passes DISC_GAP from the disc at its middle, by link 3 (a middle
    # link), its ends are far from it, and the end effector's path stays far from it.
    gaps = _capsule_gaps(ARM7, rows, c) - DISC_R
    assert gaps.min() == pytest.approx(DISC_GAP, abs=0.02)
    assert np.unravel_index(gaps.argmin(), gaps.shape) == (12, 3)
    assert gaps[[0, -1]].min() > 1.5
    assert _distance_to_polyline(c[None], path)[0] - DISC_R > 3.0
    deviation = {}
    for task in (True, False):
        q = _run_7link(task)
        assert (_capsule_gaps(ARM7, q, c) - DISC_R).min() > DISC_GAP + 0.5  # moved away from it
        assert ARM7.within_limits(q).all()
        assert _self_gap(ARM7, q) > 0.5
        deviation[task] = np.max(_distance_to_polyline(ARM7.end_effector(q), path))
    assert deviation[True] < 0.02  # the task-consistent strip kept the end effector's path
    assert deviation[False] > 1.0  # the default strip, same scene, leaves it (the test can fail)
    assert deviation[True] < 0.01 * deviation[False]
