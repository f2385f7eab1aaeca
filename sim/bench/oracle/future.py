"""The obstacles' future: their motion in the episode's world without the arm, recorded once.

Where the arm touches nothing, the obstacles of :func:`sim.episode.make_world` move exactly as in
the same world without the arm: :func:`record_future` builds the episode's world, removes the
links' bodies and shapes from the pymunk space, and steps it ``n_ticks`` times, keeping every
obstacle's position at every tick. Removing the links keeps the run bitwise identical to the real
one until the arm first touches an obstacle (checked over the campaign's modes in
``tests/test_oracle_future.py``); turning the link shapes into sensors does not: a sensor
overlapping an obstacle still starts pymunk's contact bookkeeping, and the world's speed
restoration then rescales that obstacle's velocity, which changes its last bits.

Obstacles only translate (infinite moment of inertia), so an obstacle at tick ``k`` is its shape
at tick 0 moved to ``positions[k]``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sim.bodies import LINK
from sim.episode import EpisodeConfig, make_world
from sim.world import World


@dataclass(frozen=True, eq=False)
class ObstacleFuture:
    """Every obstacle's position at every tick of an episode whose arm touches nothing.

    ``M`` obstacles, ``K = n_ticks`` ticks of ``dt`` s; tick ``k`` is world time ``k dt``.

    Attributes:
        positions: ``(K + 1, M, 2)`` body positions (disc centre, polygon circumcentre) at ticks
            ``0 .. K``.
        radii: ``(M,)`` disc radius, or the polygon's bounding radius about its body position.
        local_vertices: per obstacle ``None`` (a disc) or ``(V, 2)`` CCW vertices relative to the
            body position.
        speeds: ``(M,)`` nominal speeds (units/s): the world restores them after every tick.
        dt: the tick (s).
        link_radius: the radius of the world's links (pymunk segments; at least the world's
            ``min_link_radius``).
    """

    positions: NDArray
    radii: NDArray
    local_vertices: tuple[NDArray | None, ...]
    speeds: NDArray
    dt: float
    link_radius: float

    @property
    def n_ticks(self) -> int:
        """Ticks recorded after tick 0."""
        return len(self.positions) - 1

    @property
    def n_obstacles(self) -> int:
        """``M``."""
        return self.positions.shape[1]

    @property
    def max_speed(self) -> float:
        """The fastest nominal speed (units/s; 0 without moving obstacles)."""
        return float(self.speeds.max()) if len(self.speeds) else 0.0


def remove_arm(world: World) -> None:
    """Take the arm's links out of ``world``'s pymunk space (their bodies and shapes).

    :meth:`World.step` still poses the link bodies; nothing in the space sees them.
    """
    space = world.space
    for shape in [s for s in space.shapes if s.collision_type == LINK]:
        body = shape.body
        assert body is not None  # a link shape is always on its body
        space.remove(shape, body)


def record_future(config: EpisodeConfig) -> ObstacleFuture:
    """The obstacles' future in the world of ``config`` (:func:`sim.episode.make_world`), for
    the episode's ``n_ticks`` ticks."""
    return record(make_world(config), config.n_ticks)


def record(world: World, ticks: int) -> ObstacleFuture:
    """Take the arm out of ``world`` (:func:`remove_arm`), step it ``ticks`` times by its ``dt``
    and keep every obstacle's position at every tick (``world`` is consumed)."""
    remove_arm(world)
    q = world.q
    states = world.obstacle_states()
    positions = np.empty((ticks + 1, len(states), 2))
    positions[0] = world.obstacle_arrays()[0]
    for k in range(1, ticks + 1):
        world.step(q)
        positions[k] = world.obstacle_arrays()[0]
    return ObstacleFuture(
        positions=positions,
        radii=np.array([s.radius for s in states], dtype=float),
        local_vertices=tuple(
            None if s.vertices is None else s.vertices - s.position for s in states
        ),
        speeds=world.nominal_speeds,
        dt=world.dt,
        link_radius=float(world.link_radius),
    )
