"""The ground-truth world: a pymunk space with bouncing obstacles and the arm as kinematic bodies.

Layout (length units of the paper, time in s, no gravity):

- a static walled box ``[-box, box]^2`` (default ``box = 22``: the arm reaches 17, so obstacles
  can leave the workspace and come back; the walls are segments of radius ``WALL_RADIUS`` whose
  inner faces are the box edges);
- a static pedestal disc of ``pedestal_radius`` (default 2) around the base: obstacles bounce off
  it, so nothing parks on the base where no motion of the arm could avoid it. The pedestal and
  the walls are not obstacles of the :class:`~elastic.scene.Scene` the planner sees (link 0
  always starts inside the pedestal);
- obstacles as DYNAMIC bodies (discs and convex polygons, elasticity 1, friction 0, infinite
  moment of inertia so polygons only translate, as the planner's constant-velocity model assumes);
- the arm's links as KINEMATIC bodies (one ``Segment`` per link, link ``i`` of radius
  ``max(arm.link_radii[i], min_link_radius)``) driven with pose and velocity every step;
- scripted obstacles (:class:`sim.scenarios.Script`: the ``"scripted"`` mode, or given obstacles
  with a path) as KINEMATIC bodies too: before every step their velocity is set to carry them to
  the script's position at the step's end, where they are put exactly after it. Nothing deflects
  them (they push free obstacles away), and :meth:`World.snapshot` gives each its remaining route
  as its path, so the planner's prediction of it is exact at every step time.

Obstacle speeds are kept constant: elastic collisions between two bodies exchange speed, and a
moving link adds momentum, so after every :meth:`World.step` each obstacle's velocity is rescaled
to its own nominal speed (direction kept; a static obstacle's velocity is reset to zero). This
keeps ``Scene.max_speed`` a true bound for the planner (a scripted obstacle's speed is its
script's fastest leg). An obstacle squeezed more than
``GUARD_TOL`` through a wall by a link is put back inside the box with its velocity pointing
inward (a guard; pymunk cannot resolve a kinematic body pushing a dynamic one into a static one).

Every touch between a link and an obstacle is logged as a :class:`Contact` by a pymunk ``begin``
callback. Links do not collide with each other, with the walls or with the pedestal (shape
filters). Runs are deterministic: same arguments, same commands, bitwise-identical states.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import pymunk
from numpy.typing import ArrayLike, NDArray

from bezier.paper import GOAL, PARK
from elastic._validate import as_config, positive
from elastic.angles import wrap_angle
from elastic.arm import PlanarArm
from elastic.errors import InputError, UnknownOptionError
from elastic.scene import Circle, Polygon, Scene
from sim.bodies import (
    LINK,
    OBSTACLE,
    add_box,
    add_link,
    add_obstacle,
    extent,
    new_space,
    restore_obstacle,
)
from sim.scenarios import MODES, ObstacleSpec, generate, polygon_fraction, specs_of

GUARD_TOL = 0.05  # an obstacle this far through a wall is put back inside (tunnelling guard)


class Contact(NamedTuple):
    """A link started touching an obstacle.

    Attributes:
        time: world time (s) at the end of the substep in which the touch began.
        link: link index (0 = the link at the base).
        obstacle: obstacle index (the order of :meth:`World.snapshot`).
        point: ``(2,)`` contact point (midpoint of pymunk's two surface points).
        depth: penetration depth at the first contact point (>= 0, length units).
    """

    time: float
    link: int
    obstacle: int
    point: NDArray
    depth: float


@dataclass(frozen=True, eq=False)
class ObstacleState:
    """One obstacle's current state, for the recorder.

    Attributes:
        index: obstacle index.
        position: ``(2,)`` body position (disc centre or polygon circumcentre).
        velocity: ``(2,)`` velocity (length units / s).
        radius: bounding radius about ``position``.
        vertices: ``(V, 2)`` world CCW vertices of a polygon; ``None`` for a disc.
    """

    index: int
    position: NDArray
    velocity: NDArray
    radius: float
    vertices: NDArray | None


class World:
    """The pymunk world the arm moves in (see the module docstring for its layout and rules).

    Args:
        arm: the arm; its base is at the origin.
        mode: obstacle mode, one of :data:`sim.scenarios.MODES` (ignored with ``obstacles``).
        n_obstacles: number of generated obstacles.
        speed: obstacle speed (length units / s) in the moving modes.
        seed: seed of the layout generator.
        dt: default step (s).
        substeps: pymunk steps per :meth:`step` (each ``dt / substeps``).
        box: half-size of the walled square box.
        pedestal_radius: radius of the static disc around the base (0 for none).
        polygons: fraction of generated obstacles that are convex polygons (True = 0.5).
        q0: the arm's initial configuration (the paper's PARK by default).
        goal: the other end of the arm's task: kept clear at the start like ``q0``, and the end
            of the straight joint path the ``"crossing"`` obstacles are aimed at.
        obstacles: explicit obstacles (a Scene or a sequence of Circle / Polygon) instead of a
            generated layout; their speeds are their nominal speeds.
        min_link_radius: the physical links are at least this thick (pymunk segments).
    """

    def __init__(
        self,
        arm: PlanarArm,
        mode: str = "moving",
        n_obstacles: int = 4,
        speed: float = 1.5,
        seed: int = 0,
        dt: float = 1 / 100,
        substeps: int = 4,
        box: float = 22.0,
        pedestal_radius: float = 2.0,
        polygons: bool | float = 0.5,
        q0: ArrayLike = PARK,
        goal: ArrayLike = GOAL,
        obstacles: Scene | Sequence[Circle | Polygon] | None = None,
        min_link_radius: float = 0.05,
    ) -> None:
        self._check(arm, mode, dt, substeps, box, pedestal_radius)
        self._q = as_config(q0, arm.n, "q0").copy()
        self._qdot = np.zeros(arm.n)
        self._time = 0.0
        self._t_sub = 0.0
        self.contacts: list[Contact] = []
        if obstacles is None:
            specs = self._generate(n_obstacles, speed, seed, polygons, goal)
        else:
            specs = specs_of(obstacles, self._box)
        self._specs = tuple(specs)
        self._scripted = [i for i, s in enumerate(specs) if s.script is not None]
        self._speeds = np.array(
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
        self.link_radii = np.maximum(arm.link_radii, float(min_link_radius))
        self.link_radii.flags.writeable = False
        self.link_radius = float(self.link_radii.max())
        self._lengths = [float(x) for x in arm.lengths]
        self._build_space()
        self._pose(self._q, np.zeros(arm.n), 1.0)
        for body in self._links:
            self.space.reindex_shapes_for_body(body)

    # ----------------------------------------------------------------- construction steps
    def _check(
        self, arm: PlanarArm, mode: str, dt: float, substeps: int, box: float, pedestal: float
    ) -> None:
        """Validate and keep the arguments that do not depend on the obstacles."""
        if not isinstance(arm, PlanarArm):
            raise InputError(f"arm must be a PlanarArm, got {type(arm).__name__}")
        if mode not in MODES:
            raise UnknownOptionError("obstacle mode", mode, MODES)
        self.arm = arm
        self.mode = mode
        self._dt = positive(dt, "dt")
        if int(substeps) != substeps or substeps < 1:
            raise InputError(f"substeps must be a positive integer, got {substeps!r}")
        self._substeps = int(substeps)
        self._box = positive(box, "box")
        self._pedestal_radius = positive(pedestal, "pedestal_radius", allow_zero=True)
        if self._box <= float(arm.reach[0]) + 1.0:
            raise InputError(f"box half-size {box} must exceed the arm's reach {arm.reach[0]} + 1")

    def _generate(
        self, n_obstacles: int, speed: float, seed: int, polygons: bool | float, goal: ArrayLike
    ) -> list[ObstacleSpec]:
        """The seeded layout of :attr:`mode` (:func:`sim.scenarios.generate`)."""
        if int(n_obstacles) != n_obstacles or n_obstacles < 0:
            raise InputError(f"n_obstacles must be an integer >= 0, got {n_obstacles!r}")
        return generate(
            self.arm,
            self.mode,
            int(n_obstacles),
            positive(speed, "speed", allow_zero=True),
            np.random.default_rng(seed),
            box_half=self._box,
            pedestal_radius=self._pedestal_radius,
            polygon_fraction=polygon_fraction(polygons),
            q0=self._q,
            goal=as_config(goal, self.arm.n, "goal"),
        )

    def _build_space(self) -> None:
        """The pymunk space: box and pedestal, obstacles, links (in this order: the same order
        gives bitwise-identical runs), then the collision callbacks."""
        self.space = new_space()
        add_box(self.space, self._box, self._pedestal_radius)
        self._bodies: list[pymunk.Body] = []
        self._shape_index: dict[pymunk.Shape, int] = {}
        for i, s in enumerate(self._specs):
            body, shape = add_obstacle(self.space, s)
            self._bodies.append(body)
            self._shape_index[shape] = i
        self._links: list[pymunk.Body] = []
        self._link_index: dict[pymunk.Shape, int] = {}
        for i, length in enumerate(self._lengths):
            body, seg = add_link(self.space, length, float(self.link_radii[i]))
            self._links.append(body)
            self._link_index[seg] = i
        self.space.on_collision(LINK, OBSTACLE, begin=self._on_begin)
        self.space.on_collision(
            OBSTACLE, None, begin=self._on_obstacle_begin, separate=self._on_obstacle_separate
        )

    def _on_begin(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: object) -> None:
        a, b = arbiter.shapes
        link = self._link_index.get(a, self._link_index.get(b))
        obstacle = self._shape_index.get(a, self._shape_index.get(b))
        assert link is not None and obstacle is not None
        points = arbiter.contact_point_set.points
        if points:
            p = points[0]
            point = 0.5 * np.array([p.point_a.x + p.point_b.x, p.point_a.y + p.point_b.y])
            depth = max(0.0, -float(p.distance))
        else:
            point, depth = np.full(2, np.nan), 0.0
        self.contacts.append(Contact(self._t_sub, link, obstacle, point, depth))

    # ----------------------------------------------------------------- stepping
    def _pose(self, q: NDArray, q_end: NDArray, dt: float) -> None:
        """Put link bodies at ``q`` with velocities that carry them to ``q_end`` in ``dt``.

        Plain float arithmetic (n is small): this runs every step.
        """
        th0 = th1 = 0.0
        x0 = y0 = x1 = y1 = 0.0
        for i, body in enumerate(self._links):
            th0 += float(q[i])
            th1 += float(q_end[i])
            body.position = (x0, y0)
            body.angle = th0
            body.velocity = ((x1 - x0) / dt, (y1 - y0) / dt)
            body.angular_velocity = (th1 - th0) / dt
            length = self._lengths[i]
            x0, y0 = x0 + length * math.cos(th0), y0 + length * math.sin(th0)
            x1, y1 = x1 + length * math.cos(th1), y1 + length * math.sin(th1)

    def step(self, q: ArrayLike, qdot: ArrayLike | None = None, dt: float | None = None) -> None:
        """Advance the world by ``dt`` while the arm moves from its current pose to ``q``.

        The links are placed at the current pose (``self.q``) with the constant linear and angular
        velocities that carry each link body exactly to its pose at ``q`` after ``dt`` (the joint
        positions move along chords; the elbow's deviation from the true arc is at most
        ``l |dtheta|^2 / 8``). Joint changes are taken modulo 2 pi to (-pi, pi]. Then the space is
        stepped ``substeps`` times, obstacle speeds are restored and stray obstacles are put back.

        Args:
            q: ``(n,)`` the configuration to be at after ``dt`` (rad), e.g. ``Command.q``.
            qdot: ``(n,)`` the commanded joint velocity (rad/s), reported by :attr:`qdot`; the
                link velocities come from the pose change. Default ``(q - self.q) / dt``.
            dt: step (s); default the world's ``dt``.
        """
        q_arr = as_config(q, self.arm.n, "q")
        h = self._dt if dt is None else positive(dt, "dt")
        dq = wrap_angle(q_arr - self._q)
        self._pose(self._q, self._q + dq, h)
        ends = self._drive_scripts(h)
        sub = h / self._substeps
        for k in range(self._substeps):
            self._t_sub = self._time + (k + 1) * sub
            self.space.step(sub)
        self._time += h
        for i, p in ends:  # exactly on the script (the integration rounds)
            self._bodies[i].position = p
        self._q = q_arr.copy()
        self._qdot = dq / h if qdot is None else as_config(qdot, self.arm.n, "qdot").copy()
        self._restore_obstacles()

    def _drive_scripts(self, h: float) -> list[tuple[int, tuple[float, float]]]:
        """Set each scripted body's velocity to reach its script's position ``h`` s from now;
        ``(index, that position)`` per scripted obstacle."""
        ends = []
        for i in self._scripted:
            script = self._specs[i].script
            assert script is not None
            x, y = script.position(self._time + h)
            x0, y0 = self._bodies[i].position
            self._bodies[i].velocity = ((x - x0) / h, (y - y0) / h)
            ends.append((i, (float(x), float(y))))
        return ends

    def _restore_obstacles(self) -> None:
        """Restore nominal speeds and the box of every obstacle touched during the last step.

        Only collisions change an obstacle's velocity (no gravity, no damping), so only bodies
        in contact now or since the last step (``begin`` / ``separate`` bookkeeping) are checked.
        """
        check = self._dirty.union(i for i, c in enumerate(self._touching) if c > 0)
        self._dirty.clear()
        for i in sorted(check):
            if self._specs[i].script is not None:
                continue  # kinematic: nothing deflects it
            self._dirs[i] = restore_obstacle(
                self.space, self._bodies[i], float(self._speeds[i]), self._dirs[i],
                self._extent[i], self._box, GUARD_TOL,
            )  # fmt: skip

    def _on_obstacle_begin(
        self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: object
    ) -> None:
        for shape in arbiter.shapes:
            i = self._shape_index.get(shape)
            if i is not None:
                self._touching[i] += 1

    def _on_obstacle_separate(
        self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: object
    ) -> None:
        for shape in arbiter.shapes:
            i = self._shape_index.get(shape)
            if i is not None:
                self._touching[i] -= 1
                self._dirty.add(i)

    def set_arm(self, q: ArrayLike) -> None:
        """Teleport the arm to ``q`` at rest (no physics; no contacts are logged)."""
        self._q = as_config(q, self.arm.n, "q").copy()
        self._qdot = np.zeros(self.arm.n)
        self._pose(self._q, self._q, 1.0)
        for body in self._links:
            self.space.reindex_shapes_for_body(body)

    # ----------------------------------------------------------------- state
    @property
    def time(self) -> float:
        """World time (s): the sum of the ``dt`` of every :meth:`step`."""
        return self._time

    @property
    def dt(self) -> float:
        """Default step (s)."""
        return self._dt

    @property
    def substeps(self) -> int:
        """pymunk steps per :meth:`step`."""
        return self._substeps

    @property
    def q(self) -> NDArray:
        """``(n,)`` the arm's configuration (the last commanded ``q``)."""
        return self._q.copy()

    @property
    def qdot(self) -> NDArray:
        """``(n,)`` the arm's joint velocity during the last step (rad/s)."""
        return self._qdot.copy()

    @property
    def n_obstacles(self) -> int:
        """Number of obstacles."""
        return len(self._bodies)

    @property
    def nominal_speeds(self) -> NDArray:
        """``(M,)`` the speed each obstacle is kept at."""
        return self._speeds.copy()

    def _read_states(self) -> NDArray:
        """``(M, 4)`` rows ``(x, y, vx, vy)`` of every obstacle body."""
        rows = [(*b.position, *b.velocity) for b in self._bodies]
        return np.array(rows, dtype=float).reshape(-1, 4)

    def obstacle_arrays(self) -> tuple[NDArray, NDArray]:
        """``(positions (M, 2), velocities (M, 2))`` of the obstacle bodies (cheapest read)."""
        pv = self._read_states()
        return pv[:, :2], pv[:, 2:]

    def obstacle_states(self) -> tuple[ObstacleState, ...]:
        """Every obstacle's position, velocity, bounding radius and (polygons) world vertices."""
        pv = self._read_states()
        out = []
        for i, spec in enumerate(self._specs):
            p, v = pv[i, :2], pv[i, 2:]
            # The bodies never rotate (infinite moment), so world vertices are translated ones.
            verts = None if spec.local_vertices is None else p + spec.local_vertices
            out.append(ObstacleState(i, p, v, spec.radius, verts))
        return tuple(out)

    def snapshot(self) -> Scene:
        """The obstacles as the planner perceives them: Circles and Polygons with velocities, a
        scripted obstacle with the rest of its route as its path (its script's velocity now).

        The obstacles are built without re-validation (``Circle.trusted``, ``Polygon.trusted``):
        their shapes were validated once at construction and only translate, and the pymunk state
        is checked finite.
        """
        pv = self._read_states()
        if not np.all(np.isfinite(pv)):
            raise AssertionError(f"non-finite obstacle state in the physics: {pv.tolist()}")
        obs: list[Circle | Polygon] = []
        for i, spec in enumerate(self._specs):
            p, v = pv[i, :2], pv[i, 2:]
            path = None
            if spec.script is not None:
                v, path = spec.script.remaining(self._time)
            if spec.local_vertices is None:
                obs.append(Circle.trusted(p, spec.radius, v, path))
            else:
                obs.append(Polygon.trusted(p + spec.local_vertices, v, path))
        return Scene(obs)

    # ----------------------------------------------------------------- static geometry
    @property
    def box(self) -> float:
        """Half-size of the box: obstacles stay in ``[-box, box]^2``."""
        return self._box

    @property
    def walls(self) -> NDArray:
        """``(4, 2, 2)`` the box edges (the walls' inner faces) as segments, CCW from bottom."""
        b = self._box
        c = np.array([[-b, -b], [b, -b], [b, b], [-b, b]])
        return np.stack((c, np.roll(c, -1, axis=0)), axis=1)

    @property
    def pedestal(self) -> tuple[NDArray, float]:
        """``(center (2,), radius)`` of the static disc around the base."""
        return np.zeros(2), self._pedestal_radius

    def link_segments(self) -> tuple[NDArray, NDArray]:
        """``(a, b)`` each ``(n, 2)``: the link centrelines as pymunk has them now."""
        a = np.array([tuple(body.position) for body in self._links])
        ang = np.array([body.angle for body in self._links])
        b = a + self.arm.lengths[:, None] * np.stack((np.cos(ang), np.sin(ang)), axis=-1)
        return a, b
