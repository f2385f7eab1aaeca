"""The obstacles' motion in the pymunk world: nominal speeds kept, scripts followed, the box kept.

- Constant speeds: elastic collisions between two bodies exchange speed, and a moving link adds
  momentum, so after every step each obstacle touched since the last one has its velocity
  rescaled to its own nominal speed (direction kept; a static obstacle's velocity is reset to
  zero). This keeps ``Scene.max_speed`` a true bound for the planner (a scripted obstacle's speed
  is its script's fastest leg). Only collisions change a velocity (no gravity, no damping), so
  only the bodies in contact now or since the last step are checked (pymunk ``begin`` /
  ``separate`` bookkeeping).
- Tunnelling guard: an obstacle squeezed more than :data:`GUARD_TOL` through a wall by a link is
  put back inside the box with its velocity pointing inward (pymunk cannot resolve a kinematic
  body pushing a dynamic one into a static one).
- Scripts (:class:`sim.obstacle_spec.Script`): a scripted obstacle is a kinematic body; before every
  step its velocity is set to carry it to the script's position at the step's end, where it is
  put exactly after the step. Nothing deflects it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pymunk

from sim.obstacle_spec import ObstacleSpec

GUARD_TOL = 0.05  # an obstacle this far through a wall is put back inside (tunnelling guard)

Extent = tuple[tuple[float, float], tuple[float, float]]


def extent(s: ObstacleSpec) -> Extent:
    """``((x_lo, y_lo), (x_hi, y_hi))``: the obstacle's axis-aligned extent about its body
    position (bodies never rotate)."""
    if s.local_vertices is None:
        return (-s.radius, -s.radius), (s.radius, s.radius)
    lo, hi = s.local_vertices.min(axis=0), s.local_vertices.max(axis=0)
    return (float(lo[0]), float(lo[1])), (float(hi[0]), float(hi[1]))


def restore_obstacle(
    space: pymunk.Space,
    body: pymunk.Body,
    speed: float,
    direction: tuple[float, float],
    ext: Extent,
    box: float,
    tolerance: float,
) -> tuple[float, float]:
    """Put an obstacle body back to its nominal ``speed`` and, if it was squeezed more than
    ``tolerance`` through a wall, back inside ``[-box, box]^2`` moving inward; its direction of
    motion (unit vector) after that.

    The velocity is rescaled to ``speed`` keeping its direction; a body brought to rest (squeezed
    between a link and a wall) moves on along ``direction``, its last one; a static obstacle
    (``speed == 0``) is put back at rest.
    """
    vx, vy = body.velocity
    norm = math.hypot(vx, vy)
    if speed == 0.0:
        vx = vy = 0.0
    elif norm > 1e-12:
        k = speed / norm
        vx, vy = vx * k, vy * k
        direction = (vx / speed, vy / speed)
    else:
        vx, vy = speed * direction[0], speed * direction[1]
    x, y = body.position
    (xlo, ylo), (xhi, yhi) = ext
    b = box + tolerance
    if x + xlo < -b or x + xhi > b or y + ylo < -b or y + yhi > b:
        if x + xlo < -b or x + xhi > b:
            x = min(max(x, -box - xlo), box - xhi)
            vx = math.copysign(abs(vx), -x)
        if y + ylo < -b or y + yhi > b:
            y = min(max(y, -box - ylo), box - yhi)
            vy = math.copysign(abs(vy), -y)
        body.position = (x, y)
        space.reindex_shapes_for_body(body)
    body.velocity = (vx, vy)
    return direction


class ObstacleMotion:
    """Keeps the obstacles' bodies on their nominal motion (see the module docstring).

    Args:
        specs: the obstacles.
        bodies: their pymunk bodies, in the same order.
        shapes: each obstacle's shape -> its index.
        box: half-size of the box (length units).

    Attributes:
        speeds: ``(M,)`` the speed each obstacle is kept at (length units / s).
    """

    def __init__(
        self,
        specs: Sequence[ObstacleSpec],
        bodies: Sequence[pymunk.Body],
        shapes: dict[pymunk.Shape, int],
        box: float,
    ) -> None:
        self._specs = tuple(specs)
        self._bodies = list(bodies)
        self._shapes = shapes
        self._box = box
        self._scripted = [i for i, s in enumerate(specs) if s.script is not None]
        self.speeds = np.array(
            [float(np.linalg.norm(s.velocity)) if s.script is None else s.script.speed
             for s in specs]
        )  # fmt: skip
        self._extent = [extent(s) for s in specs]
        self._dirs = [  # each obstacle's direction of motion, kept when it stops in a squeeze
            (float(v[0]) / n, float(v[1]) / n) if n > 0 else (1.0, 0.0)
            for v, n in ((s.velocity, float(np.linalg.norm(s.velocity))) for s in specs)
        ]
        self._touching = [0] * len(specs)  # active pymunk contacts of each obstacle
        self._dirty: set[int] = set()  # obstacles whose contacts ended since the last restore

    def drive_scripts(self, time: float, h: float) -> list[tuple[int, tuple[float, float]]]:
        """Set each scripted body's velocity to reach its script's position at ``time + h`` (s)
        from where it is; ``(index, that position)`` per scripted obstacle, for :meth:`place`."""
        ends = []
        for i in self._scripted:
            script = self._specs[i].script
            assert script is not None
            x, y = script.position(time + h)
            x0, y0 = self._bodies[i].position
            self._bodies[i].velocity = ((x - x0) / h, (y - y0) / h)
            ends.append((i, (float(x), float(y))))
        return ends

    def place(self, ends: list[tuple[int, tuple[float, float]]]) -> None:
        """Put the scripted bodies exactly on their scripts (the integration rounds)."""
        for i, p in ends:
            self._bodies[i].position = p

    def restore(self, space: pymunk.Space) -> None:
        """Restore nominal speeds and the box of every obstacle touched during the last step."""
        check = self._dirty.union(i for i, c in enumerate(self._touching) if c > 0)
        self._dirty.clear()
        for i in sorted(check):
            if self._specs[i].script is not None:
                continue  # kinematic: nothing deflects it
            self._dirs[i] = restore_obstacle(
                space, self._bodies[i], float(self.speeds[i]), self._dirs[i],
                self._extent[i], self._box, GUARD_TOL,
            )  # fmt: skip

    def on_begin(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: object) -> None:
        """pymunk ``begin`` callback of an obstacle with anything: one more active contact."""
        for shape in arbiter.shapes:
            i = self._shapes.get(shape)
            if i is not None:
                self._touching[i] += 1

    def on_separate(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: object) -> None:
        """pymunk ``separate`` callback: one contact fewer; the obstacle is checked next time."""
        for shape in arbiter.shapes:
            i = self._shapes.get(shape)
            if i is not None:
                self._touching[i] -= 1
                self._dirty.add(i)
