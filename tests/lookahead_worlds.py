"""Hand-made worlds for the lookahead tests, run in the pymunk world (real contacts).

- :func:`pincer`: two discs close in on link 2 of the arm at PARK from both sides, along the
  link's normal, and stop across the place it held; they leave (radially outward) later. Their
  routes are scripted (``Circle(path=...)``), so the prediction is exact.
- :func:`goal_gate`: a disc parked on the goal pose's link 2 until ``release`` s, then leaving
  perpendicular to the link at ``speed``; the controller can be shown only the disc's current
  velocity (:func:`hide_routes`), so it does not know when the disc will leave.
- :func:`run_world`: one episode of a factory in such a world (:class:`sim.loop.EpisodeLoop`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bezier.paper import GOAL, PARK
from elastic import Circle, PlanarArm, Scene
from sim.episode import EpisodeConfig, EpisodeResult
from sim.loop import EpisodeLoop
from sim.world import World


def pincer(
    arm: PlanarArm,
    along: float = 0.52,
    radius: float = 1.25,
    speed: float = 2.5,
    arrive: tuple[float, float] = (1.7, 1.75),
    stop: float = 0.93,
    leave: tuple[float, float] = (3.6, 2.9),
) -> list[Circle]:
    """Two discs of ``radius`` reaching ``p`` (the point ``along`` link 2 at PARK) from both
    sides along the link's normal at ``speed``, at the times ``arrive``; each stops ``stop``
    from ``p`` (overlapping the link's place at PARK) and leaves at ``leave`` radially outward
    at the same speed."""
    elbow, tip = arm.fk(np.asarray(PARK))[1:]
    p = elbow + along * (tip - elbow)
    d = (tip - elbow) / np.linalg.norm(tip - elbow)
    n = np.array([-d[1], d[0]])
    out = p / np.linalg.norm(p)
    discs = []
    for side, t_in, t_out in ((1.0, arrive[0], leave[0]), (-1.0, arrive[1], leave[1])):
        rest = p + side * stop * n
        start = rest + side * speed * t_in * n
        gone = rest + 3.0 * speed * out
        discs.append(Circle(start, radius, path=([t_in, t_out, t_out + 3.0], [rest, rest, gone])))
    return discs


def goal_gate(
    arm: PlanarArm, release: float, speed: float, radius: float = 0.8, along: float = 3.5
) -> list[Circle]:
    """A disc centred ``along`` link 2 of the GOAL pose (on the link), parked until
    ``release`` s, then leaving perpendicular to the link, away from the base, at ``speed``."""
    elbow, tip = arm.fk(np.asarray(GOAL))[1:]
    u = (tip - elbow) / np.linalg.norm(tip - elbow)
    away = np.array([u[1], -u[0]])
    c = elbow + along * u
    if away @ c < 0:
        away = -away
    far = c + away * speed * 10.0
    return [Circle(c, radius, path=([release, release + 10.0], [c, far]))]


def hide_routes(scene: Scene) -> Scene:
    """The snapshot without the obstacles' routes: each keeps its current velocity only."""
    return Scene(Circle(o.center, o.radius, o.velocity) for o in scene.obstacles)


class HiddenRoutes:
    """A controller seen through :func:`hide_routes` (a probe around the real one)."""

    def __init__(self, inner: Any) -> None:
        self.inner = inner

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)

    def step(self, q: NDArray, scene: Scene, dt: float) -> Any:
        return self.inner.step(q, hide_routes(scene), dt)


def run_world(
    config: EpisodeConfig,
    arm: PlanarArm,
    obstacles: list[Circle],
    factory: Callable[[PlanarArm, NDArray, EpisodeConfig], Any],
) -> EpisodeResult:
    """One episode of ``config`` (its legs, duration, rate) in the world of ``obstacles``."""
    world = World(arm, obstacles=obstacles, q0=PARK, goal=GOAL, dt=config.dt)
    loop = EpisodeLoop(config, arm, world, factory, None, None)
    try:
        while loop.k < config.n_ticks and not loop.finished:
            loop.step()
        return loop.finish()
    finally:
        loop.close()


def turning_disc(
    arm: PlanarArm, turn: float, speed: float, radius: float = 1.0, lateral: float = 4.5
) -> list[Circle]:
    """A disc moving parallel to link 2 of the GOAL pose, ``lateral`` beside it, that turns at
    ``turn`` s by 90 degrees straight at the link's middle (then keeps going)."""
    elbow, tip = arm.fk(np.asarray(GOAL))[1:]
    aim = 0.5 * (elbow + tip)
    u = (tip - elbow) / np.linalg.norm(tip - elbow)
    n = np.array([-u[1], u[0]])
    if n @ aim < 0:
        n = -n
    corner = aim + n * lateral
    start = corner - u * speed * turn
    return [Circle(start, radius, path=([turn, turn + 10.0], [corner, corner - n * speed * 10.0]))]


class Probe:
    """Records, per tick of a replanner, ``(now, q_now, command, continuation)``."""

    def __init__(self, inner: Any, hide: bool = False) -> None:
        self.inner, self.hide = inner, hide
        self.rows: list[tuple[float, NDArray, Any, Any]] = []

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)

    def step(self, q: NDArray, scene: Scene, dt: float) -> Any:
        now = self.inner.time
        cmd = self.inner.step(q, hide_routes(scene) if self.hide else scene, dt)
        self.rows.append((now, q.copy(), cmd, self.inner.continuation))
        return cmd
