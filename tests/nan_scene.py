"""Test double: a Scene whose clearance kernel reports nan, for the fail-closed tests.

:class:`NaNClearanceSceneDouble` is not a real component: it stands for a perception fault or a
kernel bug that makes a clearance nan. Every consumer (the certificates, the bubbles, the strip,
the replanner) must then treat the configuration as in collision. The real ``Scene`` refuses
non-finite obstacles; this double injects the nan below that check.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from elastic.geometry.arm import PlanarArm
from elastic.geometry.clearance import ClearanceKernel
from elastic.geometry.scene import LinkDistances, Obstacle, Scene
from elastic.geometry.witnesses import LinkWitnesses

NanWhere = Callable[[NDArray], NDArray]


def everywhere(q: NDArray) -> NDArray:
    """``(...)`` True for every configuration of ``q (..., n)``."""
    return np.ones(np.shape(q)[:-1], dtype=bool)


class NaNKernelDouble:
    """Test double of :class:`~elastic.geometry.clearance.ClearanceKernel`: the real kernel's
    answers with
    nan wherever ``nan_where(q)`` is True (other attributes delegate to the real kernel)."""

    def __init__(self, real: ClearanceKernel, nan_where: NanWhere) -> None:
        self._real = real
        self._nan_where = nan_where

    def __getattr__(self, name: str) -> Any:
        return getattr(self._real, name)

    def clearance(self, q: Any, dt: Any = None, exact_below: float = np.inf) -> NDArray:
        q = np.asarray(q, dtype=float)
        return np.where(self._nan_where(q), np.nan, self._real.clearance(q, dt, exact_below))

    def per_obstacle(self, q: Any, dt: Any = None, exact_below: float = np.inf) -> NDArray:
        q = np.asarray(q, dtype=float)
        out = self._real.per_obstacle(q, dt, exact_below)
        return np.where(self._nan_where(q)[..., None], np.nan, out)

    def repulsion(
        self, q: NDArray, dt: Any, d0: float, k_r: float
    ) -> tuple[NDArray, NDArray | None]:
        """nan clearances where ``nan_where``; then no torques, as ``external_torques_witnesses``
        gives for witnesses with a nan distance."""
        clear, ext = self._real.repulsion(q, dt, d0, k_r)
        mask = self._nan_where(np.asarray(q, dtype=float))
        return np.where(mask, np.nan, clear), None if mask.any() else ext

    def witnesses(self, q: NDArray, dt: Any = None, within: float = np.inf) -> LinkWitnesses:
        w = self._real.witnesses(q, dt, within)
        mask = self._nan_where(np.asarray(q, dtype=float))[..., None, None]
        return w._replace(distance=np.where(mask, np.nan, w.distance))


class NaNClearanceSceneDouble(Scene):
    """Test double of :class:`~elastic.geometry.scene.Scene`: real obstacles, but every clearance
    and
    distance at a configuration where ``nan_where(q)`` is True (default: everywhere) is nan."""

    def __init__(self, obstacles: Iterable[Obstacle], nan_where: NanWhere = everywhere) -> None:
        super().__init__(obstacles)
        self._nan_where = nan_where

    def kernel(self, arm: PlanarArm) -> ClearanceKernel:
        return NaNKernelDouble(super().kernel(arm), self._nan_where)  # type: ignore[return-value]

    def distances(self, arm: PlanarArm, q: Any, dt: Any = None) -> LinkDistances:
        d = super().distances(arm, q, dt)
        mask = self._nan_where(np.asarray(q, dtype=float))[..., None, None]
        return d._replace(distance=np.where(mask, np.nan, d.distance))
