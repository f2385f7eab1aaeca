"""The ground-truth world: a pymunk space with bouncing obstacles and the arm as kinematic bodies.

Layout (length units of the paper, time in s, no gravity):

- a static walled box ``[-box, box]^2`` (default ``box = 22``: the arm reaches 17, so obstacles
  can leave the workspace and come back; the walls are segments of radius ``WALL_RADIUS`` whose
  inner faces are the box edges);
- a static pedestal disc of ``pedestal_radius`` (default 2) around the base: obstacles bounce off
  it, so nothing parks on the base where no motion of the arm could avoid it. The pedestal and
  the walls are not obstacles of the :class:`~elastic.geometry.scene.Scene` the planner sees (link 0
  always starts inside the pedestal);
- obstacles as DYNAMIC bodies (discs and convex polygons, elasticity 1, friction 0, infinite
  moment of inertia so polygons only translate, as the planner's constant-velocity model assumes);
- the arm's links as KINEMATIC bodies (:mod:`sim.arm_bodies`: one ``Segment`` per link, link
  ``i`` of radius ``max(arm.link_radii[i], min_link_radius)``) driven with pose and velocity
  every step;
- scripted obstacles (:class:`sim.obstacle_spec.Script`: the ``"scripted"`` mode, or given obstacles
  with a path) as KINEMATIC bodies too, driven along their scripts; :meth:`World.snapshot` gives
  each its remaining route as its path, so the planner's prediction of it is exact at every step
  time.

Obstacle speeds are kept constant and obstacles squeezed through a wall are put back
(:mod:`sim.obstacle_motion`), so ``Scene.max_speed`` is a true bound for the planner.

Every touch between a link and an obstacle is logged as a :class:`~sim.contacts.Contact` by a
pymunk ``begin`` callback (:mod:`sim.contacts`). Links do not collide with each other, with the
walls or with the pedestal (shape filters). Runs are deterministic: same arguments, same
commands, bitwise-identical states.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pymunk
from numpy.typing import ArrayLike, NDArray

from bezier.paper import GOAL, PARK
from elastic.errors import InputError, UnknownOptionError
from elastic.geometry.angles import wrap_angle
from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Circle, Polygon, Scene
from elastic.validate import as_config, positive
from sim.arm_bodies import ArmBodies
from sim.bodies import LINK, OBSTACLE, add_box, add_obstacle, new_space
from sim.contacts import Contact, ContactLog
from sim.obstacle_motion import ObstacleMotion
from sim.obstacle_spec import ObstacleSpec
from sim.rate_limits import RateLimiter
from sim.scenarios import MODES, generate, polygon_fraction, specs_of

__all__ = ["Contact", "ObstacleState", "World"]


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
        min_link_radius: every physical link is at least this thick (its pymunk segment).

    Attributes:
        link_radii: ``(n,)`` read-only: each link's segment radius,
            ``max(arm.link_radii[i], min_link_radius)`` (length units).
        link_radius: the thickest of them (a conservative single value).
        contacts: every :class:`~sim.contacts.Contact` so far, in the order they began.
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
        self._rates = RateLimiter(arm)
        self._time = 0.0
        if obstacles is None:
            specs = self._generate(n_obstacles, speed, seed, polygons, goal)
        else:
            specs = specs_of(obstacles, self._box)
        self._specs = tuple(specs)
        self._build_space(float(min_link_radius))
        self.link_radii: NDArray = self._arm_bodies.radii
        self.link_radius = float(self.link_radii.max())
        self.contacts: list[Contact] = self._contact_log.contacts
        self._arm_bodies.pose(self._q, np.zeros(arm.n), 1.0)
        self._arm_bodies.reindex(self.space)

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

    def _build_space(self, min_link_radius: float) -> None:
        """The pymunk space: box and pedestal, obstacles, links (in this order: the same order
        gives bitwise-identical runs), then the collision callbacks."""
        self.space = new_space()
        add_box(self.space, self._box, self._pedestal_radius)
        self._bodies: list[pymunk.Body] = []
        shape_index: dict[pymunk.Shape, int] = {}
        for i, s in enumerate(self._specs):
            body, shape = add_obstacle(self.space, s)
            self._bodies.append(body)
            shape_index[shape] = i
        self._arm_bodies = ArmBodies(self.space, self.arm, min_link_radius)
        self._contact_log = ContactLog(self._arm_bodies.index, shape_index)
        self._motion = ObstacleMotion(self._specs, self._bodies, shape_index, self._box)
        self.space.on_collision(LINK, OBSTACLE, begin=self._contact_log.begin)
        self.space.on_collision(
            OBSTACLE, None, begin=self._motion.on_begin, separate=self._motion.on_separate
        )

    # ----------------------------------------------------------------- stepping
    def step(self, q: ArrayLike, qdot: ArrayLike | None = None, dt: float | None = None) -> None:
        """Advance the world by ``dt`` while the arm moves from its current pose to ``q``.

        The links are placed at the current pose (``self.q``) with the constant linear and angular
        velocities that carry each link body exactly to its pose at ``q`` after ``dt`` (the joint
        positions move along chords; the elbow's deviation from the true arc is at most
        ``l |dtheta|^2 / 8``). Joint changes are taken modulo 2 pi to (-pi, pi]. An arm with
        acceleration or jerk limits takes the change those limits allow, and a command asking for
        more is counted (:mod:`sim.rate_limits`, :attr:`accel_violations`). Then the space is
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
        dq, clamped = self._rates.apply(dq, h)
        if clamped:
            q_arr, qdot = self._q + dq, None
        self._arm_bodies.pose(self._q, self._q + dq, h)
        ends = self._motion.drive_scripts(self._time, h)
        sub = h / self._substeps
        for k in range(self._substeps):
            self._contact_log.time = self._time + (k + 1) * sub
            self.space.step(sub)
        self._time += h
        self._motion.place(ends)
        self._q = q_arr.copy()
        self._qdot = dq / h if qdot is None else as_config(qdot, self.arm.n, "qdot").copy()
        self._motion.restore(self.space)

    def braking_pose(self, dt: float | None = None) -> NDArray:
        """``(n,)`` where the arm gets in ``dt`` (default the world's) braking as hard as its rate
        limits allow (:meth:`RateLimiter.braking <sim.rate_limits.RateLimiter.braking>`); its
        current pose for an arm without them. Commanding it is never a violation."""
        h = self._dt if dt is None else positive(dt, "dt")
        return self._q + self._rates.braking(h)

    def set_arm(self, q: ArrayLike) -> None:
        """Teleport the arm to ``q`` at rest (no physics; no contacts are logged)."""
        self._q = as_config(q, self.arm.n, "q").copy()
        self._qdot = np.zeros(self.arm.n)
        self._rates.reset(self.arm.n)
        self._arm_bodies.pose(self._q, self._q, 1.0)
        self._arm_bodies.reindex(self.space)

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
        """``(n,)`` the arm's configuration (the last commanded ``q``, or where the rate limits
        let it go)."""
        return self._q.copy()

    @property
    def qdot(self) -> NDArray:
        """``(n,)`` the arm's joint velocity during the last step (rad/s): the commanded one, or
        the pose change over the step when none was given or the rate limits clamped it."""
        return self._qdot.copy()

    @property
    def qddot(self) -> NDArray:
        """``(n,)`` the arm's joint acceleration over the last step (rad/s^2): the second
        difference of the configurations taken, ``(q_k - 2 q_{k-1} + q_{k-2}) / dt^2``."""
        return self._rates.acceleration.copy()

    @property
    def rates(self) -> tuple[NDArray, NDArray]:
        """``(velocity (n,), acceleration (n,))`` of the last step by finite differences of the
        configurations taken (rad/s, rad/s^2): what a controller measures."""
        return self._rates.velocity.copy(), self._rates.acceleration.copy()

    @property
    def jerk(self) -> NDArray:
        """``(n,)`` the arm's joint jerk over the last step (rad/s^3): the third difference."""
        return self._rates.jerk.copy()

    @property
    def accel_violations(self) -> int:
        """Commands that asked for more than the arm's ``max_joint_accel`` (0 without one)."""
        return self._rates.accel_violations

    @property
    def jerk_violations(self) -> int:
        """Commands that asked for more than the arm's ``max_joint_jerk`` (0 without one)."""
        return self._rates.jerk_violations

    @property
    def n_obstacles(self) -> int:
        """Number of obstacles."""
        return len(self._bodies)

    @property
    def nominal_speeds(self) -> NDArray:
        """``(M,)`` the speed each obstacle is kept at."""
        return self._motion.speeds.copy()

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
        scripted obstacle with the rest of its route as its path (its script's velocity now; the
        velocity alone for a script that is not announced).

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
                if not spec.script.announced:
                    path = None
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
        return self._arm_bodies.segments()
