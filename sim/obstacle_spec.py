"""An obstacle of the pymunk world before it starts: its initial state (:class:`ObstacleSpec`)
and, for a scripted one, its route in world time (:class:`Script`), which the world drives it along
(:mod:`sim.obstacle_motion`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from elastic.errors import InputError
from elastic.geometry.paths import ObstaclePath


@dataclass(frozen=True, eq=False)
class Script:
    """A scripted obstacle's route in world time: piecewise linear through ``centers`` at
    ``times``, its last velocity kept past the end, or repeated with period ``times[-1]`` when
    ``loop`` (then ``centers[-1] == centers[0]``).

    Attributes:
        times: ``(K,)`` s, ``times[0] == 0``, strictly increasing, K >= 2.
        centers: ``(K, 2)`` positions of the obstacle's reference point (the disc centre or the
            polygon's vertex centroid).
        loop: repeat the route.
        announced: the snapshot gives the route to the planner (else only the velocity now).
    """

    times: NDArray
    centers: NDArray
    loop: bool = False
    announced: bool = True

    def __post_init__(self) -> None:
        t, c = np.asarray(self.times, dtype=float), np.asarray(self.centers, dtype=float)
        if t.ndim != 1 or len(t) < 2 or c.shape != (len(t), 2) or t[0] != 0:
            raise InputError(f"a script needs times (K >= 2,) from 0 and centers (K, 2): {t}, {c}")
        if self.loop and not np.array_equal(c[0], c[-1]):
            raise InputError("a looped script must end where it starts")
        lap = ObstaclePath.from_knots(t[1:], c[1:], c[0])  # validates the knots
        if self.loop:  # two laps: a snapshot's remaining route covers at least one
            ahead = ObstaclePath.trusted(
                np.concatenate((t, t[1:] + t[-1])), np.vstack((lap.offsets, lap.offsets[1:]))
            )
        else:
            ahead = lap
        object.__setattr__(self, "_lap", lap)
        object.__setattr__(self, "_ahead", ahead)

    @property
    def speed(self) -> float:
        """The fastest leg's speed (length units / s)."""
        lap: ObstaclePath = self.__dict__["_lap"]
        return lap.speed

    def _phase(self, t: float) -> float:
        return t % float(self.times[-1]) if self.loop else t

    def position(self, t: float) -> NDArray:
        """``(2,)`` where the obstacle is at world time ``t`` (s, >= 0)."""
        lap: ObstaclePath = self.__dict__["_lap"]
        return self.centers[0] + lap.at(self._phase(t))

    def remaining(self, t: float) -> tuple[NDArray, ObstaclePath | None]:
        """``(velocity (2,), path)`` at world time ``t``: the route from there as an obstacle's
        path (at least one lap of a looped route; None past the end of a finite one)."""
        ahead: ObstaclePath = self.__dict__["_ahead"]
        _, rest = ahead.after(self._phase(t))
        return (ahead.rates[-1] if rest is None else rest.velocity), rest


@dataclass(frozen=True, eq=False)
class ObstacleSpec:
    """One obstacle's initial state.

    Attributes:
        center: ``(2,)`` position of the body (the disc centre or the polygon's circumcentre).
        velocity: ``(2,)`` initial velocity (length units / s); its norm is the obstacle's speed.
        radius: bounding radius about ``center`` (the disc radius for a circle).
        local_vertices: ``(V, 2)`` CCW polygon vertices relative to ``center``; ``None`` for a
            circle.
        script: the route of a scripted obstacle (``center`` its start, ``velocity`` its first
            velocity), or None for a free (bouncing) one.
    """

    center: NDArray
    velocity: NDArray
    radius: float
    local_vertices: NDArray | None = None
    script: Script | None = None

    @property
    def is_circle(self) -> bool:
        """True for a disc, False for a convex polygon."""
        return self.local_vertices is None
