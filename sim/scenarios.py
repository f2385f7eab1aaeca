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
    - ``"dense"``: ``"moving"`` with discs only (the campaign runs it at 10-14 discs of 1.5-3.5
      units/s: :data:`sim.bench.campaign.jobs.FAMILIES`).
    - ``"waits"``: obstacle 0 is a disc parked on the goal pose (on the last link of the arm at
      ``goal``) or in the corridor (on the arm at the middle of the straight joint path), which
      leaves after :data:`PARK_TIME` s along the link's normal at ``speed`` to beyond the arm's
      reach, never to block the goal pose again; the rest move as in ``"moving"``. Its route is
      not announced: the snapshot shows it at rest until it moves, then its velocity
      (:attr:`Script.announced`), as a person in the way would be seen.
    - ``"scripted"``: every obstacle patrols a closed route of 2-4 waypoints (:class:`Script`,
      repeated forever) at a speed that changes from leg to leg (the fastest leg at ``speed``),
      pausing at some waypoints; the world moves it exactly along the route and the snapshot
      gives the planner its remaining route, so the prediction is exact
      (:mod:`elastic.geometry.paths`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from bezier.paper import GOAL, PARK
from elastic.errors import InputError, UnknownOptionError
from elastic.geometry.arm import PlanarArm
from elastic.geometry.primitives import point_segment
from elastic.geometry.scene import Circle, Polygon, Scene
from sim.obstacle_spec import ObstacleSpec, Script

MODES: tuple[str, ...] = ("static", "moving", "crossing", "mixed", "scripted", "dense", "waits")
NEEDS_SPEED: tuple[str, ...] = ("crossing", "scripted", "waits")  # modes that need speed > 0

CROSSING_TIME: tuple[float, float] = (1.0, 3.0)  # s until a crossing obstacle reaches the path
MAX_TRIES = 2000  # rejection-sampling attempts per obstacle
SCRIPT_WAYPOINTS: tuple[int, int] = (2, 4)  # waypoints of a scripted route besides its start
SCRIPT_LEG_SPEED: tuple[float, float] = (0.4, 1.0)  # a leg's speed, in units of ``speed``
SCRIPT_PAUSE: tuple[float, float] = (0.3, 1.2)  # s of a pause at a waypoint (half of them)
PARK_TIME: tuple[float, float] = (2.0, 5.0)  # s a "waits" disc stays parked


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
        InputError: a mode of :data:`NEEDS_SPEED` with zero speed, or no valid placement after
            :data:`MAX_TRIES` attempts (too many or too large obstacles for the box).
    """
    if mode not in MODES:
        raise UnknownOptionError("obstacle mode", mode, MODES)
    if mode in NEEDS_SPEED and speed <= 0:
        raise InputError(f"mode {mode!r} needs speed > 0, got {speed}")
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
        kind = _kind(mode, i, n_obstacles)
        for _ in range(MAX_TRIES):
            radius = float(rng.uniform(r_lo, r_hi))
            polygon = rng.random() < polygon_fraction and kind not in ("dense", "parked")
            verts = random_polygon(rng, radius) if polygon else None
            script = None
            if kind == "parked":
                script = _parked_route(rng, site, radius, speed)
                if script is not None:
                    specs.append(ObstacleSpec(script.centers[0], np.zeros(2), radius, None, script))
                    break
                continue
            if kind == "crossing":
                motion = _crossing_motion(rng, site, radius, speed)
            elif kind == "scripted":
                script = _scripted_route(rng, site, radius, speed)
                motion = None if script is None else (script.centers[0], script.remaining(0.0)[0])
            else:
                motion = _free_motion(rng, site, radius, 0.0 if kind == "static" else speed)
            if motion is not None and site.fits(motion[0], radius, specs):
                specs.append(ObstacleSpec(motion[0], motion[1], radius, verts, script))
                break
        else:
            raise InputError(
                f"could not place obstacle {i} of {n_obstacles} (mode {mode!r}) after "
                f"{MAX_TRIES} tries: use fewer or smaller obstacles or a larger box"
            )
    return specs


def _kind(mode: str, i: int, n: int) -> str:
    """What obstacle ``i`` of ``n`` is in ``mode``: a mode of its own, or "parked"."""
    if mode == "mixed":
        return "static" if i < n // 2 else "moving"
    if mode == "waits":
        return "parked" if i == 0 else "moving"
    return mode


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


def _scripted_route(
    rng: np.random.Generator, site: _Site, radius: float, speed: float
) -> Script | None:
    """A closed route from a start through 2-4 waypoints within the arm's reach (plus the
    obstacle's radius) and back, each leg at a
    random fraction of ``speed`` (the fastest at ``speed``), pausing at half the waypoints; None
    when a leg passes within ``gap`` of the pedestal (no arm motion could avoid it there)."""
    keep_off = site.pedestal_radius + radius + site.gap
    outer = min(float(site.arm.reach[0]) + radius, site.box_half - radius - site.gap)
    count = int(rng.integers(SCRIPT_WAYPOINTS[0], SCRIPT_WAYPOINTS[1] + 1))
    ang = rng.uniform(0, 2 * np.pi, count + 1)
    dist = rng.uniform(keep_off, outer, count + 1)
    points = np.stack((dist * np.cos(ang), dist * np.sin(ang)), axis=-1)
    points = np.vstack((points, points[:1]))
    if float(point_segment(np.zeros(2), points[:-1], points[1:])[0].min()) < keep_off:
        return None
    fractions = rng.uniform(*SCRIPT_LEG_SPEED, count + 1)
    fractions /= fractions.max()
    pauses = np.where(rng.random(count + 1) < 0.5, rng.uniform(*SCRIPT_PAUSE, count + 1), 0.0)
    times, centers = [0.0], [points[0]]
    for k in range(count + 1):
        length = float(np.hypot(*(points[k + 1] - points[k])))
        times.append(times[-1] + length / (speed * fractions[k]))
        centers.append(points[k + 1])
        if pauses[k] > 0 and k < count:  # wait at the waypoint (not at the start: it loops)
            times.append(times[-1] + float(pauses[k]))
            centers.append(points[k + 1])
    return Script(np.array(times), np.array(centers), loop=True)


def _parked_route(
    rng: np.random.Generator, site: _Site, radius: float, speed: float
) -> Script | None:
    """A disc centred on the last link of the arm at ``goal`` (or, half the time, on one of the
    last two links at the middle of the straight joint path), parked for :data:`PARK_TIME` s, then
    leaving along the link's normal at ``speed`` until it is clear of the arm's reach (or at the
    box's edge), to the side from which, once it is ``gap`` clear of the arm at ``goal``, it stays
    so, keeps ``gap`` off the pedestal and does not cross the workspace (it travels at most the
    exit radius); None when there is no such side, or it does not
    clear the arm at ``q0`` by ``gap``."""
    arm = site.arm
    on_goal = rng.random() < 0.5
    q = site.goal if on_goal else site.q0 + rng.uniform(0.4, 0.6) * (site.goal - site.q0)
    joints = arm.fk(q)
    link = arm.n - 1 if on_goal else int(rng.integers(max(arm.n - 2, 0), arm.n))
    a, b = joints[link], joints[link + 1]
    center = a + rng.uniform(0.3, 1.0) * (b - a)
    out = min(float(arm.reach[0]) + radius + site.gap, site.box_half - radius - site.gap)
    cc, keep_off = float(center @ center), site.pedestal_radius + radius + site.gap
    if cc < keep_off**2 or cc >= out**2:
        return None
    if _arm_distance(arm, site.q0, center) < radius + site.gap:
        return None
    normal = np.array([a[1] - b[1], b[0] - a[0]]) / float(np.linalg.norm(b - a))
    best: tuple[float, float, NDArray] | None = None
    for away in (normal, -normal):
        ca = float(center @ away)
        travel = -ca + float(np.sqrt(ca**2 - cc + out**2))  # |center + travel away| = out
        route = center + np.linspace(0.0, travel, 64)[:, None] * away
        if travel > out or float(np.sqrt((route * route).sum(axis=1)).min()) < keep_off:
            continue
        clear = np.array([_arm_distance(arm, site.goal, p) for p in route]) - radius
        left = np.flatnonzero(clear >= site.gap)
        if len(left) and (best is None or clear[left[0] :].min() > best[0]):
            best = (float(clear[left[0] :].min()), travel, away)
    if best is None or best[0] < site.gap:
        return None
    _, travel, away = best
    gone = center + travel * away
    leave = float(rng.uniform(*PARK_TIME))
    gone_at = leave + travel / speed
    times = [0.0, leave, gone_at, gone_at + 1.0]  # the last knot: at rest there from then on
    return Script(np.array(times), np.array([center, center, gone, gone]), announced=False)


def polygon_fraction(polygons: bool | float) -> float:
    """The fraction of polygons: ``polygons`` in [0, 1], or 0.5 for True and 0 for False."""
    if isinstance(polygons, bool):
        return 0.5 if polygons else 0.0
    f = float(polygons)
    if not 0.0 <= f <= 1.0:
        raise InputError(f"polygons must be a bool or a fraction in [0, 1], got {polygons!r}")
    return f


def specs_of(obstacles: Scene | Sequence[Circle | Polygon], box_half: float) -> list[ObstacleSpec]:
    """The specs of given obstacles (their speeds are their nominal ones; an obstacle with a path
    is scripted along it); each must lie inside the box ``[-box_half, box_half]^2``
    (:class:`InputError` otherwise)."""
    obs = obstacles.obstacles if isinstance(obstacles, Scene) else tuple(obstacles)
    specs = []
    for i, o in enumerate(obs):
        if not isinstance(o, (Circle, Polygon)):
            raise InputError(f"obstacle {i} must be a Circle or Polygon, got {type(o).__name__}")
        c = o.center
        script = None if o.path is None else Script(o.path.times, c + o.path.offsets)
        local = o.vertices - c if isinstance(o, Polygon) else None
        specs.append(ObstacleSpec(c.copy(), o.velocity.copy(), o.radius, local, script))
    for i, s in enumerate(specs):
        if np.any(np.abs(s.center) > box_half - s.radius):
            raise InputError(f"obstacle {i} at {s.center.tolist()} is not inside the box")
    return specs
