"""A tiny moving world for the replanner tests: circles bouncing in a box and off a pedestal.

No physics engine. Each disc moves at constant velocity, reflecting elastically (exact time of
impact) off the walls of the box ``[-half, half]^2`` and off a fixed pedestal disc of radius
``pedestal`` at the origin, so nothing ever sits on the arm's base. Discs pass through each other
and never react to the arm. A disc may be *parked* (at rest) until ``release`` seconds, may stop
for good at ``stop`` seconds, and exists only from ``appear`` seconds on: the tests use that to
cover the goal or the strip for a while.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Circle, Scene

_EPS = 1e-12


@dataclass
class Disc:
    """One disc: centre (2,), radius, velocity (2,) while moving in ``[release, stop)``; it is
    part of the world from ``appear`` seconds on."""

    center: NDArray
    radius: float
    velocity: NDArray
    release: float = 0.0
    stop: float = np.inf
    appear: float = 0.0


class MovingWorld:
    """Discs bouncing in a box around a pedestal.

    Args:
        discs: the discs (see :meth:`random` for a seeded layout).
        half: half-width of the box (length units).
        pedestal: radius of the fixed disc at the origin the discs bounce off.
    """

    def __init__(self, discs: Sequence[Disc], half: float = 20.0, pedestal: float = 3.0) -> None:
        self.discs = [
            Disc(
                np.array(d.center, float),
                float(d.radius),
                np.array(d.velocity, float),
                d.release,
                d.stop,
                d.appear,
            )
            for d in discs
        ]
        self.half = float(half)
        self.pedestal = float(pedestal)
        self.time = 0.0

    @classmethod
    def random(
        cls,
        seed: int,
        count: int = 3,
        *,
        radius: tuple[float, float] = (1.0, 2.0),
        speed: tuple[float, float] = (1.0, 2.0),
        half: float = 20.0,
        pedestal: float = 3.0,
        arm: PlanarArm | None = None,
        keep_clear: Sequence[ArrayLike] = (),
        gap: float = 2.0,
    ) -> MovingWorld:
        """Seeded layout: discs inside the box, off the pedestal and each other, and at least
        ``gap`` from the arm at each configuration of ``keep_clear``."""
        rng = np.random.default_rng(seed)
        discs: list[Disc] = []
        segs = [arm.segments(np.asarray(q, float)) for q in keep_clear] if arm else []
        while len(discs) < count:
            r = rng.uniform(*radius)
            c = rng.uniform(-half + r, half - r, size=2)
            if np.linalg.norm(c) < pedestal + r + gap:
                continue
            if any(np.linalg.norm(c - d.center) < r + d.radius for d in discs):
                continue
            if any(_dist_to_segments(c, a, b) < r + gap for a, b in segs):
                continue
            ang = rng.uniform(0, 2 * np.pi)
            v = rng.uniform(*speed) * np.array([np.cos(ang), np.sin(ang)])
            discs.append(Disc(c, r, v))
        return cls(discs, half, pedestal)

    def _moving(self, d: Disc, t: float) -> bool:
        return d.release <= t < d.stop

    def snapshot(self) -> Scene:
        """The discs present now, with the velocity they move at (zero while parked)."""
        return Scene(
            Circle(d.center, d.radius, d.velocity if self._moving(d, self.time) else (0.0, 0.0))
            for d in self.discs
            if d.appear <= self.time + _EPS
        )

    def step(self, dt: float) -> None:
        """Advance ``dt`` seconds, reflecting exactly at every wall and pedestal impact."""
        end = self.time + dt
        for d in self.discs:
            t = self.time
            while t < end - _EPS:
                # Motion only inside [release, stop).
                if t < d.release:
                    t = min(end, d.release)
                    continue
                if t >= d.stop:
                    break
                seg_end = min(end, d.stop)
                t = self._advance(d, t, seg_end)
        self.time = end

    def _advance(self, d: Disc, t: float, end: float) -> float:
        """Move ``d`` from ``t`` toward ``end`` until the first impact (or end); return the time."""
        h = end - t
        hit, normal = h, None
        lim = self.half - d.radius
        for k in range(2):
            v = d.velocity[k]
            if v > _EPS:
                th = (lim - d.center[k]) / v
            elif v < -_EPS:
                th = (-lim - d.center[k]) / v
            else:
                continue
            if 0 <= th < hit:
                hit, normal = th, np.eye(2)[k] * -np.sign(v)
        # Pedestal: |c + v s| = pedestal + r, approaching (c . v < 0).
        rad = self.pedestal + d.radius
        c, v = d.center, d.velocity
        a = float(v @ v)
        b = float(c @ v)
        if a > _EPS and b < 0:
            disc = b * b - a * (float(c @ c) - rad * rad)
            if disc >= 0:
                th = (-b - np.sqrt(disc)) / a
                if 0 <= th < hit:
                    hit = max(th, 0.0)
                    normal = (c + v * hit) / rad
        d.center = d.center + d.velocity * hit
        if normal is not None:
            d.velocity = d.velocity - 2 * float(d.velocity @ normal) * normal
        return t + hit


def _dist_to_segments(p: NDArray, a: NDArray, b: NDArray) -> float:
    ab = b - a
    t = np.clip(np.sum((p - a) * ab, axis=-1) / np.maximum(np.sum(ab * ab, axis=-1), _EPS), 0, 1)
    return float(np.min(np.linalg.norm(p - (a + t[:, None] * ab), axis=-1)))
