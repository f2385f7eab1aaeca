"""The validity checks OMPL's Python bindings allow, each as an :class:`OmplPlanner` variant.

:class:`~elastic.planners.ompl_planner.OmplPlanner` chooses its checks in one method,
``_install_checks(si, scene, angles)``; the variants here override it to measure the others side
by side (:data:`CHECKS`, in the order of the report):

kernel     the project's batched numpy kernel (``Scene.kernel(arm).clearance``) once per state,
           OMPL's discrete motion validator every ``resolution`` rad: the callback the README
           reported OMPL with until issue 10, kept here only to measure what it cost;
discrete   the closed-form scalar callback (:mod:`elastic.planners.ompl_check`), OMPL's discrete
motion
           validator (C++): ``OmplPlanner(motion_check="discrete")``;
batched    the closed-form callback for single states, and a Python ``MotionValidator`` checking
           a motion's states every ``resolution`` rad in one batched kernel call;
certify    the closed-form callback, and a ``MotionValidator`` running numpy
           :func:`~elastic.planners.certify.certify_path` on each motion (one batched call per
           bisection
           level: exact between samples);
certified  the closed-form callback, and the same bubble certificate in scalar arithmetic with a
           memo of clearances (:meth:`~elastic.planners.ompl_check.ScalarClearance.certify`):
           ``OmplPlanner``'s default, the fastest we found.

Every variant keeps the planner's contract: its path is resampled and certified by
``certify_path``, so a discrete check that missed a collision between samples is a failure.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Scene
from elastic.planners.certify import certify_path
from elastic.planners.ompl_planner import OmplPlanner

CHECKS: tuple[str, ...] = ("kernel", "discrete", "batched", "certify", "certified")
Angles = Callable[[Any], tuple[float, ...]]


class KernelCallbackOmpl(OmplPlanner):
    """The old callback: one batched-kernel call per state, OMPL's discrete motion checks."""

    def _install_checks(self, si: Any, scene: Scene, angles: Angles) -> tuple[Any, ...]:
        kernel = scene.kernel(self.arm)

        def is_valid(state: Any) -> bool:
            return bool(kernel.clearance(np.array(angles(state))) > 0.0)

        si.setStateValidityChecker(is_valid)
        return (is_valid,)


class BatchedMotionOmpl(OmplPlanner):
    """Closed-form states; a motion's states every ``resolution`` rad in one kernel call."""

    def _install_checks(self, si: Any, scene: Scene, angles: Angles) -> tuple[Any, ...]:
        checks = super()._install_checks(si, scene, angles)  # motion_check="discrete": states
        kernel, step = scene.kernel(self.arm), self.resolution

        class BatchedMotionValidator(self._ob.MotionValidator):  # type: ignore[name-defined]
            def checkMotion(self, s1: Any, s2: Any) -> bool:
                a, b = np.array(angles(s1)), np.array(angles(s2))
                k = max(1, math.ceil(float(np.max(np.abs(b - a))) / step))
                f = np.linspace(0.0, 1.0, k + 1)[:, None]
                return bool(np.all(kernel.clearance(a + f * (b - a)) > 0.0))  # nan fails

        validator = BatchedMotionValidator(si)
        si.setMotionValidator(validator)
        return (*checks, validator)


class NumpyCertifyOmpl(OmplPlanner):
    """Closed-form states; ``certify_path`` (numpy) on each motion."""

    def _install_checks(self, si: Any, scene: Scene, angles: Angles) -> tuple[Any, ...]:
        checks = super()._install_checks(si, scene, angles)  # motion_check="discrete": states
        arm: PlanarArm = self.arm

        class NumpyCertifyValidator(self._ob.MotionValidator):  # type: ignore[name-defined]
            def checkMotion(self, s1: Any, s2: Any) -> bool:
                return certify_path(arm, scene, np.array((angles(s1), angles(s2)))).ok

        validator = NumpyCertifyValidator(si)
        si.setMotionValidator(validator)
        return (*checks, validator)


_VARIANTS: dict[str, tuple[type[OmplPlanner], str]] = {
    "kernel": (KernelCallbackOmpl, "discrete"),
    "discrete": (OmplPlanner, "discrete"),
    "batched": (BatchedMotionOmpl, "discrete"),
    "certify": (NumpyCertifyOmpl, "discrete"),
    "certified": (OmplPlanner, "certified"),
}


def planner_with_check(check: str, arm: PlanarArm, resolution_deg: float, **kwargs: Any) -> Any:
    """An OMPL planner (``OmplPlanner`` arguments in ``kwargs``) validating with ``check``."""
    cls, motion_check = _VARIANTS[check]
    return cls(arm, resolution_deg, motion_check=motion_check, **kwargs)
