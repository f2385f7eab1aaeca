"""One episode of the shuttle task: the loop shared by ``python -m sim.dynamic`` and the benchmark.

The paper's arm (lengths (10, 7), base at the origin) starts at PARK in a :class:`~sim.world.World`
and shuttles PARK -> GOAL -> PARK ...; every leg gets a new controller from
``controller_factory(arm, goal, config)``. Each control tick (``dt = 1 / config.rate`` s of
simulated time):

1. command: the controller (a :class:`~sim.controller.Controller`) perceives
   ``scene = world.snapshot()`` (geometry and velocities only) and returns
   ``command = controller.step(q_now, scene, dt)``; ``tick_ms`` is the wall time of this call;
2. latency: the call is charged ``L`` ticks of simulated time (``config.latency``,
   :mod:`sim.latency`); for the first ``L - 1`` the world moves while the arm holds still
   (``world.step(q_now, 0)``, counted in ``latency_ticks``);
3. actuate: ``world.step(command.q, command.qdot)`` moves the links and the obstacles; pymunk is
   the ground truth, every link-obstacle touch is a contact;
4. legs: an arrival is counted, and a rested arrival starts the next leg (or ends the episode);
5. record: the recorder (if any) logs every tick (the step's events and ``tick_ms`` at the first
   of its ticks); the progress callback (if any) gets a :class:`~sim.results.Progress`.

When the controller is ``done`` (at its goal) and the arm has rested ``dwell`` s, the next leg
starts toward the other end (``legs`` legs in all, 0 = until ``duration``). The clearance metric
is the clearance at ``q_now`` against the snapshot the controller saw, taken from
``command.clearance`` when the command carries a finite one (the :class:`Replanner` computes it
anyway) and from ``scene.clearance`` otherwise (and at the ticks the arm held while its
controller computed); the final state is measured once at the end.

With ``latency`` "none" or a fixed charge, everything except the wall-clock fields
(``wall_seconds``, ``tick_ms``) is a deterministic function of the :class:`EpisodeConfig`; with
"measured" the machine's speed decides when commands take effect. ``run_episode`` never prints;
Ctrl-C ends the loop after the step in progress (:mod:`sim.interrupt`; one while the first
controller is built, after the first step) and returns the partial result with
``interrupted=True`` (the recording gets an ``interrupted`` event). Every controller that has a
``close()`` is closed when its leg ends, and the last one when the episode ends, also on an
exception or Ctrl-C, before Ctrl-C stops being deferred: a planner process an episode's
controller starts exists only while a Ctrl-C would end the loop between ticks.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from numpy.typing import NDArray

from bezier.planner import BezierPlanner
from elastic.control.replanner import Replanner
from elastic.errors import InputError, UnknownOptionError
from elastic.geometry.arm import PlanarArm
from elastic.params import StripParams
from elastic.planners.global_planner import GlobalPlanner
from elastic.spacetime.params import LookaheadParams
from sim.controller import ControllerFactory
from sim.episode_config import (
    MAX_RATE,
    MAX_SPEED,
    MAX_TICKS,
    EpisodeConfig,
    make_arm,
    make_world,
)
from sim.interrupt import deferred_sigint
from sim.loop import EpisodeLoop
from sim.results import EpisodeResult, Progress

if TYPE_CHECKING:
    from sim.record import Recorder

# The config and its builders live in sim.episode_config; every program imports them from here.
__all__ = [
    "MAX_RATE",
    "MAX_SPEED",
    "MAX_TICKS",
    "STRATEGIES",
    "ControllerFactory",
    "EpisodeConfig",
    "EpisodeResult",
    "Progress",
    "elastic_controller",
    "make_arm",
    "make_world",
    "run_episode",
]


def elastic_controller(
    arm: PlanarArm,
    goal: NDArray,
    config: EpisodeConfig,
    *,
    fallback: bool = True,
    predict: bool = True,
    lookahead: bool = True,
) -> Replanner:
    """The "elastic" strategy: a strip seeded by the Bezier planner, the global C-space fallback.

    ``fallback=False``, ``predict=False`` and ``lookahead=False`` build the benchmark's ablations
    (no fallback planner; strip nodes checked against the current snapshot only,
    ``StripParams.predict``; the myopic controller, ``Replanner(lookahead=None)``). Under
    ``config.latency == "measured"`` the plans are made beside the loop (``fallback_mode
    "process"``: the world sees their real time, the tick never waits for them); with "none" or
    a fixed charge inside the tick (``"sync"``: deterministic).
    """
    res = float(config.resolution_deg)
    # The Bezier planner is the paper's 2-link method; other arms start from the global planner.
    if arm.n == 2:
        first: Any = BezierPlanner(arm, resolution_deg=res)
    else:
        first = GlobalPlanner(arm, resolution_deg=res)
    return Replanner(
        arm,
        goal,
        first,
        GlobalPlanner(arm, resolution_deg=res) if fallback else None,
        max_joint_speed=float(config.max_joint_speed),
        strip=StripParams(predict=predict),
        fallback_mode="process" if config.latency == "measured" else "sync",
        lookahead=LookaheadParams() if lookahead else None,
    )


STRATEGIES: dict[str, ControllerFactory] = {"elastic": elastic_controller}
"""The controllers ``run_episode`` builds by ``config.strategy`` without an explicit factory (the
benchmark's other strategies pass theirs: :mod:`sim.bench.strategies`)."""


def run_episode(
    config: EpisodeConfig,
    *,
    controller_factory: ControllerFactory | None = None,
    recorder: Recorder | None = None,
    progress: Callable[[Progress], None] | None = None,
    realtime: bool = False,
    clock: Callable[[], float] = time.perf_counter,
) -> EpisodeResult:
    """Run one episode (see the module docstring); returns its :class:`EpisodeResult`.

    Latency (``config.latency``, :mod:`sim.latency`): each ``controller.step`` is charged a
    computation time ``c`` ("none": 0; seconds: that; "measured": its wall time). The command
    computed from the snapshot at tick ``k`` is executed over tick ``k + L - 1``, with ``L =
    max(1, ceil(c / dt))``, and the next snapshot is taken at tick ``k + L``. During the ``L - 1``
    ticks before it the world moves and the arm holds still where its previous command took it
    (a position-controlled arm whose last command "be at ``q_now`` after ``dt``" is done holds
    that set-point), for every strategy alike; a step that fits in one tick costs nothing extra.
    Under "measured", a controller that plans beside the loop (``catch_up()``, e.g. an
    asynchronous :class:`~elastic.control.replanner.Replanner`) is given the wall time its
    background
    plan needs between steps, so that the plan becomes usable its wall-clock duration after its
    request in simulated time, however fast the simulation runs.

    Args:
        config: the episode.
        controller_factory: ``(arm, goal (n,), config) -> Controller``
            (:class:`sim.controller.Controller`). Default: ``STRATEGIES[config.strategy]``.
        recorder: a :class:`sim.record.Recorder` (or None). One built without a world gets this
            episode's world attached (static geometry logged). It is flushed, not closed: the
            caller owns it.
        progress: called with a :class:`Progress` about :data:`sim.loop.PROGRESS_HZ` times per
            simulated second and once at the end.
        realtime: pace the loop so simulated time does not run ahead of the wall clock.
        clock: the wall clock (s) of ``tick_ms`` (so of the "measured" latency), of
            ``wall_seconds`` and of the pacing; a test passes a fake one.

    Raises:
        InputError: ``config`` is not an EpisodeConfig; UnknownOptionError: no factory and an
        unknown ``config.strategy``.
    """
    if not isinstance(config, EpisodeConfig):
        raise InputError(f"config must be an EpisodeConfig, got {type(config).__name__}")
    if controller_factory is None:
        if config.strategy not in STRATEGIES:
            raise UnknownOptionError("strategy", config.strategy, tuple(STRATEGIES))
        controller_factory = STRATEGIES[config.strategy]
    arm = make_arm(config)
    world = make_world(config, arm)
    measured = config.latency == "measured"
    episode: EpisodeLoop | None = None
    # Ctrl-C is deferred from before the first controller is built (it may start a planner
    # process) until the last is closed, after an exception too.
    with deferred_sigint() as interrupted:
        try:
            episode = EpisodeLoop(config, arm, world, controller_factory, recorder, progress, clock)
            while episode.k < config.n_ticks and not episode.finished:
                episode.step()
                if interrupted():
                    raise KeyboardInterrupt
                if realtime and not episode.finished:
                    episode.pace()
                if measured:
                    episode.catch_up()
        except KeyboardInterrupt:
            if episode is None:  # a second Ctrl-C while the first controller was built
                raise
            episode.result.interrupted = True
        finally:
            if episode is not None:
                episode.close()
    assert episode is not None
    return episode.finish()
