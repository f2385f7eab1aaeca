"""Seeded initial obstacle layouts for the pymunk world, one generator per obstacle mode.

A layout is a list of :class:`ObstacleSpec` (plain numpy: centre, velocity, shape); the world turns
it into pymunk bodies. Placement is rejection sampling with a seeded ``numpy.random.Generator``:
every obstacle's bounding disc is inside the box, clear of the other obstacles, of the pedestal and
of the arm at its start and goal configurations by at least ``gap``; the same seed gives the same
layout.

Modes:
    - ``"static"``: obstacles placed at rest.
    - ``"moving"``: every obstacle moves at ``speed`` in a random direction (bouncing in the world).
    - ``"crossing"``: each obstacle is aimed at a point swept by the arm along the middle 80 % of
      the straight joint path ``q0 -> goal`` and reaches it after 1-3 s, so it crosses the arm's
      nominal path.
    - ``"mixed"``: the first ``n // 2`` obstacles static, the rest moving.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from bezier.paper import GOAL, PARK
from elastic.arm import PlanarArm
from elastic.errors import InputError, UnknownOptionError
from elastic.geometry import point_segment
from elastic.scene import Circle, Polygon, Scene

MODES: tuple[str, ...] = ("static", "moving", "crossing", "mixed")

CROSSING_TIME: tuple[float, float] = (1.0, 3.0)  # s until a crossing obstacle reaches the path
MAX_TRIES = 2000  # rejection-sampling attempts per obstacle


@dataclass(frozen=True, eq=False)
class ObstacleSpec:
    """One obstacle's initial state.

    Attributes:
        center: ``(2,)`` position of the body (the disc centre or the polygon's circumcentre).
        velocity: ``(2,)`` initial velocity (length units / s); its norm is the obstacle's speed.
        radius: bounding radius about ``center`` (the disc radius for a circle).
        local_vertices: ``(V, 2)`` CCW polygon vertices relative to ``center``; ``None`` for a
            circle.
    """

    center: NDArray
    velocity: NDArray
    radius: float
    local_vertices: NDArray | None = None

    @property
    def is_circle(self) -> bool:
        """True for a disc, False for a convex polygon."""
        return self.local_vertices is None


def random_polygon(rng: np.random.Generator, radius: float) -> NDArray:
    """A random convex polygon ``(V, 2)`` (3-6 vertices, CCW) inscribed in a circle of ``radius``.

    Vertices lie on the circle at angles ``2 pi j / V`` jittered by at most 30 % of ``pi / V``, so
    consecutive gaps stay below pi: the polygon is strictly convex and contains its circumcentre.
    """
    v = int(rng.integers(3, 7))
    jitter = rng.uniform(-0.3, 0.3, v) * np.pi / v
    ang = rng.uniform(0, 2 * np.pi) + 2 * np.pi * np.arange(v) / v + jitter
    return radius * np.stack((np.cos(ang), np.sin(ang)), axis=-1)


def _arm_distance(arm: PlanarArm, q: NDArray, c: NDArray) -> float:
    """Distance from point ``c`` to the arm's link capsules at ``q``."""
    a, b = arm.segments(q)
    return float(point_segment(c, a, b)[0].min()) - arm.link_radius


def generate(
    arm: PlanarArm,
    mode: str,
    n_obstacles: int,
    speed: float,
    rng: np.random.Generator,
    *,
    box_half: float,
    pedestal_radius: float,
    polygon_fraction: float,
    q0: ArrayLike = PARK,
    goal: ArrayLike = GOAL,
    radius_range: Sequence[float] = (0.6, 1.6),
    gap: float = 1.0,
) -> list[ObstacleSpec]:
    """Place ``n_obstacles`` obstacles for ``mode`` (see the module docstring).

    Args:
        arm: the arm (at ``q0`` and at ``goal`` it is clear of every obstacle by ``gap``).
        mode: one of :data:`MODES`.
        n_obstacles: how many obstacles (>= 0).
        speed: obstacle speed (length units / s) for the moving kinds; must be > 0 for
            ``"crossing"``.
        rng: the seeded generator (consumed in a fixed order: same seed, same layout).
        box_half: the box is ``[-box_half, box_half]^2``.
        pedestal_radius: radius of the static disc around the base.
        polygon_fraction: probability that an obstacle is a convex polygon rather than a disc.
        q0: the arm's start configuration; ``goal``: the end of the crossing path.
        radius_range: (min, max) bounding radius of an obstacle.
        gap: minimum free distance between obstacles, pedestal, walls and the arm at ``q0``.

    Raises:
        UnknownOptionError: unknown ``mode``.
        InputError: ``"crossing"`` with zero speed, or no valid placement after
            :data:`MAX_TRIES` attempts (too many or too large obstacles for the box).
    """
    if mode not in MODES:
        raise UnknownOptionError("obstacle mode", mode, MODES)
    if mode == "crossing" and speed <= 0:
        raise InputError(f"mode 'crossing' needs speed > 0, got {speed}")
    q0_arr = np.asarray(q0, dtype=float)
    goal_arr = np.asarray(goal, dtype=float)
    r_lo, r_hi = float(radius_range[0]), float(radius_range[1])
    free = (2 * box_half) ** 2 - np.pi * pedestal_radius**2
    if n_obstacles * np.pi * (r_lo + gap / 2) ** 2 > 0.9 * free:  # 0.9: densest disc packing
        raise InputError(
            f"cannot place {n_obstacles} obstacles of radius >= {r_lo} with gap {gap} in a box of "
            f"half-size {box_half}: their discs need more than the box's area"
        )
    site = _Site(arm, q0_arr, goal_arr, float(box_half), float(pedestal_radius), float(gap))
    specs: list[ObstacleSpec] = []
    for i in range(n_obstacles):
        kind = ("static" if i < n_obstacles // 2 else "moving") if mode == "mixed" else mode
        for _ in range(MAX_TRIES):
            radius = float(rng.uniform(r_lo, r_hi))
            verts = random_polygon(rng, radius) if rng.random() < polygon_fraction else None
            if kind == "crossing":
                motion = _crossing_motion(rng, site, radius, speed)
            else:
                motion = _free_motion(rng, site, radius, speed if kind == "moving" else 0.0)
            if motion is not None and site.fits(motion[0], radius, specs):
                specs.append(ObstacleSpec(motion[0], motion[1], radius, verts))
                break
        else:
            raise InputError(
                f"could not place obstacle {i} of {n_obstacles} (mode {mode!r}) after "
                f"{MAX_TRIES} tries: use fewer or smaller obstacles or a larger box"
            )
    return specs


@dataclass(frozen=True, eq=False)
class _Site:
    """Where obstacles are placed: the box, the pedestal and the arm at both ends of its task."""

    arm: PlanarArm
    q0: NDArray
    goal: NDArray
    box_half: float
    pedestal_radius: float
    gap: float

    def fits(self, center: NDArray, radius: float, placed: Sequence[ObstacleSpec]) -> bool:
        """A disc of ``radius`` at ``center`` is inside the box and ``gap`` clear of the
        pedestal, of the arm at ``q0`` and ``goal``, and of the obstacles already placed."""
        r, gap = radius, self.gap
        if np.any(np.abs(center) > self.box_half - r - gap):
            return False
        if np.linalg.norm(center) < self.pedestal_radius + r + gap:
            return False
        if min(_arm_distance(self.arm, q, center) for q in (self.q0, self.goal)) < r + gap:
            return False
        return not any(np.linalg.norm(center - o.center) < r + o.radius + gap for o in placed)


def _free_motion(
    rng: np.random.Generator, site: _Site, radius: float, speed: float
) -> tuple[NDArray, NDArray]:
    """A uniform position in the box and a uniform direction at ``speed``."""
    lim = site.box_half - radius - site.gap
    center = rng.uniform(-lim, lim, 2)
    ang = rng.uniform(0, 2 * np.pi)
    return center, speed * np.array([np.cos(ang), np.sin(ang)])


def _crossing_motion(
    rng: np.random.Generator, site: _Site, radius: float, speed: float
) -> tuple[NDArray, NDArray] | None:
    """A start from which the obstacle reaches, after :data:`CROSSING_TIME` s, a point swept by
    the arm on the middle 80 % of the straight joint path ``q0 -> goal``; None when the
    straight run there would be deflected by the pedestal."""
    s, u = rng.random(2)
    q = site.q0 + (0.1 + 0.8 * s) * (site.goal - site.q0)  # not on the path's ends
    arm = site.arm
    joints = arm.fk(q)
    link = min(int(u * arm.n), arm.n - 1)
    frac = u * arm.n - link
    target = joints[link] + frac * (joints[link + 1] - joints[link])
    ang = rng.uniform(0, 2 * np.pi)
    direction = np.array([np.cos(ang), np.sin(ang)])
    center = target - speed * rng.uniform(*CROSSING_TIME) * direction
    if float(point_segment(np.zeros(2), center, target)[0]) < site.pedestal_radius + radius:
        return None
    return center, speed * direction


def polygon_fraction(polygons: bool | float) -> float:
    """The fraction of polygons: ``polygons`` in [0, 1], or 0.5 for True and 0 for False."""
    if isinstance(polygons, bool):
        return 0.5 if polygons else 0.0
    f = float(polygons)
    if not 0.0 <= f <= 1.0:
        raise InputError(f"polygons must be a bool or a fraction in [0, 1], got {polygons!r}")
    return f


def specs_of(obstacles: Scene | Sequence[Circle | Polygon], box_half: float) -> list[ObstacleSpec]:
    """The specs of given obstacles (their speeds are their nominal ones); each must lie inside
    the box ``[-box_half, box_half]^2`` (:class:`InputError` otherwise)."""
    obs = obstacles.obstacles if isinstance(obstacles, Scene) else tuple(obstacles)
    specs = []
    for i, o in enumerate(obs):
        if isinstance(o, Circle):
            specs.append(ObstacleSpec(o.center.copy(), o.velocity.copy(), o.radius))
        elif isinstance(o, Polygon):
            c = o.center
            specs.append(ObstacleSpec(c.copy(), o.velocity.copy(), o.radius, o.vertices - c))
        else:
            raise InputError(f"obstacle {i} must be a Circle or Polygon, got {type(o).__name__}")
    for i, s in enumerate(specs):
        if np.any(np.abs(s.center) > box_half - s.radius):
            raise InputError(f"obstacle {i} at {s.center.tolist()} is not inside the box")
    return specs
