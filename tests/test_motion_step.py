"""Tests of elastic.control.motion.certified_step: the batched end clearances give the verdicts
of the one-motion-at-a-time definition (each halving certified on its own), and nan fails."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.typing import NDArray

from elastic.control import evasion
from elastic.control.motion import certified_step, choose_motion
from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Circle, Scene
from elastic.params import ReplannerParams
from elastic.planners.certify import certify_motion, certify_path
from tests.nan_scene import NaNClearanceSceneDouble
from tests.test_certify import random_scene

ARM2 = PlanarArm([10.0, 10.0], link_radius=0.3)
DT = 0.01


def sequential_step(
    arm: PlanarArm,
    scene: Scene,
    q0: NDArray,
    target: NDArray,
    rho0: float,
    certificate: str,
    params: ReplannerParams,
) -> NDArray | None:
    """The definition: the clipped step, then halved, each end measured by its certificate."""
    limit = params.max_joint_speed * DT
    dq = np.clip(target - q0, -limit, limit)
    for _ in range(params.max_halvings + 1):
        q = q0 + dq
        if certificate == "robust":
            ok = certify_motion(arm, scene, q0, q, DT, margin=params.margin, rho_a=rho0,
                                max_depth=params.motion_depth)  # fmt: skip
        else:
            ok = certify_path(arm, scene, np.stack((q0, q)), (0.0, DT), margin=params.margin).ok
        if ok:
            return q
        if not np.any(dq):
            break
        dq = 0.5 * dq
    return None


@pytest.mark.parametrize("certificate", ["robust", "predicted"])
def test_certified_step_is_the_sequential_definition(certificate: str) -> None:
    rng = np.random.default_rng(5)
    params = ReplannerParams(max_joint_speed=2.0, margin=0.05)
    found = refused = 0
    for case in range(150):
        scene = random_scene(rng, moving=True)
        q0 = rng.uniform(-np.pi, np.pi, 2)
        target = q0 if case % 10 == 0 else q0 + rng.uniform(-0.1, 0.1, 2)
        rho0 = float(scene.clearance(ARM2, q0))
        got = certified_step(ARM2, scene, q0, target, DT, rho0, certificate, params)
        want = sequential_step(ARM2, scene, q0, target, rho0, certificate, params)
        assert (got is None) == (want is None)
        if want is not None:
            assert got is not None and np.array_equal(got, want)
            found += 1
        else:
            refused += 1
    assert found > 20 and refused > 5


@pytest.mark.parametrize("certificate", ["robust", "predicted"])
def test_certified_step_fails_on_nan(certificate: str) -> None:
    """A nan clearance at the ends (the arm at q0 measured clear) certifies no step."""
    params = ReplannerParams(max_joint_speed=2.0)
    q0 = np.array([0.3, 0.4])
    tip = ARM2.end_effector(q0)
    obstacles = [Circle(tip + np.array([3.0, 0.0]), 0.5, (10.0, 0.0))]
    real = Scene(obstacles)
    rho0 = 0.1  # below the truth (about 2.2): the robust shortcut never applies, ends measured
    target = q0 + 0.02
    assert certified_step(ARM2, real, q0, target, DT, rho0, certificate, params) is not None

    def off_q0(x: NDArray) -> NDArray:
        return ~np.isclose(x, q0).all(-1)

    nan = NaNClearanceSceneDouble(obstacles, off_q0)
    assert certified_step(ARM2, nan, q0, target, DT, rho0, certificate, params) is None
    assert sequential_step(ARM2, nan, q0, target, rho0, certificate, params) is None


def sequential_choice(
    arm: PlanarArm,
    scene: Scene,
    q0: NDArray,
    rho0: float,
    params: ReplannerParams,
    preferred_q: NDArray,
    keep: NDArray | None,
) -> tuple[NDArray, str, str]:
    """choose_motion's definition with every step certified on its own (no batched ends)."""
    evading = keep is not None
    safe = not evasion.in_danger(arm, scene, q0, DT, rho0, params, evading)
    if safe and evading:
        safe = not evasion.losing(arm, scene, q0, preferred_q, DT, rho0, params)
    if safe:
        q = sequential_step(arm, scene, q0, preferred_q, rho0, "robust", params)
        if q is not None:
            return q, "follow", "robust"
    cands, kinds, order = evasion.evasion_order(
        arm, scene, q0, DT, params, preferred_q, "follow", keep
    )
    for certificate in ("robust", "predicted"):
        for i in order:
            q = sequential_step(arm, scene, q0, cands[i], rho0, certificate, params)
            if q is not None:
                return q, "evade" if kinds[i] == "keep" else kinds[i], certificate
    return q0.copy(), "hold", "none"


def test_choose_motion_is_the_sequential_definition() -> None:
    """With obstacles closing in (evasion, both certificates, forced holds), the batched
    measurements pick the motion the one-at-a-time definition picks, bit for bit."""
    rng = np.random.default_rng(8)
    params = ReplannerParams(max_joint_speed=2.0)
    modes = set()
    for case in range(120):
        q0 = rng.uniform(-np.pi, np.pi, 2)
        tip = ARM2.end_effector(q0)
        c = tip + rng.uniform(-3.0, 3.0, 2)
        v = rng.uniform(-40.0, 40.0, 2)
        scene = Scene([Circle(c, rng.uniform(0.3, 1.0), v), *random_scene(rng, True).obstacles])
        rho0 = float(scene.clearance(ARM2, q0))
        if not rho0 > 0:
            continue
        preferred = q0 + rng.uniform(-0.02, 0.02, 2)
        keep = rng.uniform(-0.02, 0.02, 2) if case % 2 else None
        got = choose_motion(ARM2, scene, q0, DT, rho0, params, preferred, "follow", keep)
        want = sequential_choice(ARM2, scene, q0, rho0, params, preferred, keep)
        assert np.array_equal(got[0], want[0]) and got[1:] == want[1:]
        modes.add((got[1], got[2]))
    assert {("evade", "robust"), ("evade", "predicted"), ("follow", "robust")} <= modes
