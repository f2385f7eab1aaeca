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

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from bezier.planner import BezierPlanner
from elastic._validate import RESOLUTION_DEG_RANGE
from elastic.arm import PlanarArm
from elastic.cspace import GlobalPlanner
from elastic.errors import InputError, UnknownOptionError
from elastic.params import StripParams
from elastic.replanner import Replanner
from sim import arms
from sim.arms import shuttle_ends
from sim.controller import Controller
from sim.interrupt import deferred_sigint
from sim.latency import Latency, check_latency
from sim.loop import EpisodeLoop
from sim.results import EpisodeResult, Progress
from sim.scenarios import MODES
from sim.world import World

if TYPE_CHECKING:
    from sim.record import Recorder

MAX_RATE = 1000.0
"""Hz. A tick of the elastic controller costs about 0.5 ms here, and the world steps pymunk 4
times per tick: past 1 kHz a run can no longer keep up with real time for a viewer."""
MAX_SPEED = 50.0
"""Units/s of an obstacle: it crosses the 44-unit box in under a second. Faster obstacles test
no avoidance (the arm's joints move at about 1 rad/s) and tunnel through the walls."""
MAX_TICKS = 100_000_000
"""Ticks of one episode (``duration * rate``): about 12 days at 100 Hz."""

ControllerFactory = Callable[[PlanarArm, NDArray, "EpisodeConfig"], Controller]
"""``(arm, goal (n,), config) -> controller``: builds the controller of one leg."""


def _is_int(v: Any) -> bool:
    return isinstance(v, (int, np.integer)) and not isinstance(v, bool)


def _number(v: Any, name: str, valid: str, ok: Callable[[float], bool]) -> None:
    if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
        raise InputError(f"{name} must be a number {valid}, got {v!r}")
    if not (math.isfinite(float(v)) and ok(float(v))):
        raise InputError(f"{name} must be finite and {valid}, got {v!r}")


@dataclass(frozen=True)
class EpisodeConfig:
    """Everything that determines an episode (lengths in the paper's units, times in s).

    Attributes:
        mode: obstacle mode, one of :data:`sim.scenarios.MODES`.
        n_obstacles: number of obstacles (integer >= 0).
        speed: obstacle speed (units/s, in [0, :data:`MAX_SPEED`]; > 0 for "crossing").
        polygons: fraction of obstacles that are convex polygons, in [0, 1].
        seed: seed of the obstacle layout (integer >= 0).
        duration: simulated seconds (> 0); the episode has ``round(duration * rate)`` ticks,
            at least 1 and at most :data:`MAX_TICKS`.
        rate: control rate (Hz, in (0, :data:`MAX_RATE`]).
        max_joint_speed: joint speed limit (rad/s, > 0).
        link_radius: half-width of the links (units, >= 0), one value or one per link; None
            keeps the arm's own (:func:`sim.arms.make_arm`: a preset's radii, 0.1 for "paper").
        resolution_deg: planner resolution (degrees, in ``elastic.RESOLUTION_DEG_RANGE``).
        legs: legs to run (integer >= 0; 0 = until ``duration``).
        dwell: rest at a goal before the next leg (s, >= 0).
        strategy: name of the controller; run_episode knows the names in :data:`STRATEGIES`
            (the others are passed as an explicit factory); any label is accepted with one.
        latency: what a controller's computation costs in simulated time (:mod:`sim.latency`):
            "none" (nothing: the world waits), "measured" (the wall time of each step) or a
            fixed number of seconds per step (>= 0). The programs run "measured".
        arm: the robot, a preset of :data:`elastic.arm.PRESETS` or lengths ``"L1,L2,..."``
            (:mod:`sim.arms`); it shuttles between :func:`sim.arms.shuttle_ends`.
        joint_limits: ``(lo, hi)`` or None per joint (rad); None keeps the arm's own.

    Raises:
        InputError: a bad value (the message says what is valid); UnknownOptionError for
            ``mode``.
    """

    mode: str = "moving"
    n_obstacles: int = 4
    speed: float = 1.5
    polygons: float = 0.5
    seed: int = 0
    duration: float = 20.0
    rate: float = 100.0
    max_joint_speed: float = 1.0
    link_radius: float | tuple[float, ...] | None = None
    resolution_deg: float = 5.0
    legs: int = 0
    dwell: float = 0.5
    strategy: str = "elastic"
    latency: Latency = "none"
    arm: str = "paper"
    joint_limits: tuple[tuple[float, float] | None, ...] | None = None

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise UnknownOptionError("obstacle mode", self.mode, MODES)
        for name in ("n_obstacles", "seed", "legs"):
            v = getattr(self, name)
            if not _is_int(v) or v < 0:
                raise InputError(f"{name} must be an integer >= 0, got {v!r}")
        _number(
            self.speed, "speed", f"in [0, {MAX_SPEED:g}] (units/s)", lambda v: 0 <= v <= MAX_SPEED
        )
        if self.mode == "crossing" and self.speed <= 0:
            raise InputError(f"speed must be > 0 for mode 'crossing', got {self.speed!r}")
        _number(self.polygons, "polygons", "in [0, 1]", lambda v: 0 <= v <= 1)
        _number(self.duration, "duration", "> 0 (simulated s)", lambda v: v > 0)
        _number(self.rate, "rate", f"in (0, {MAX_RATE:g}] (Hz)", lambda v: 0 < v <= MAX_RATE)
        _number(self.max_joint_speed, "max_joint_speed", "> 0 (rad/s)", lambda v: v > 0)
        lo, hi = RESOLUTION_DEG_RANGE
        _number(self.resolution_deg, "resolution_deg", f"in [{lo:g}, {hi:g}] degrees",
                lambda v: lo <= v <= hi)  # fmt: skip
        _number(self.dwell, "dwell", ">= 0 (s)", lambda v: v >= 0)
        ticks = float(self.duration) * float(self.rate)
        if not (ticks <= MAX_TICKS and round(ticks) >= 1):
            raise InputError(
                f"duration * rate must give 1 to {MAX_TICKS:.0e} ticks, got {self.duration!r} s "
                f"at {self.rate!r} Hz"
            )
        if not isinstance(self.strategy, str) or not self.strategy:
            raise InputError(f"strategy must be a non-empty str, got {self.strategy!r}")
        object.__setattr__(self, "latency", check_latency(self.latency))
        for name in ("link_radius", "joint_limits"):  # hashable and JSON-ready: tuples
            value = getattr(self, name)
            if isinstance(value, list):
                object.__setattr__(self, name, tuple(value))
        shuttle_ends(self.arm, make_arm(self))  # the arm, its overrides and its ends are valid

    @property
    def dt(self) -> float:
        """Control period ``1 / rate`` (s)."""
        return 1.0 / float(self.rate)

    @property
    def n_ticks(self) -> int:
        """Ticks of a full episode: ``round(duration * rate)``."""
        return round(float(self.duration) * float(self.rate))


def make_arm(config: EpisodeConfig) -> PlanarArm:
    """The configured arm (:func:`sim.arms.make_arm`)."""
    return arms.make_arm(config.arm, config.link_radius, config.joint_limits)


def make_world(config: EpisodeConfig, arm: PlanarArm | None = None) -> World:
    """The episode's world (starts with the arm at the shuttle's PARK end)."""
    arm = make_arm(config) if arm is None else arm
    park, goal = shuttle_ends(config.arm, arm)
    return World(
        arm,
        mode=config.mode,
        n_obstacles=int(config.n_obstacles),
        speed=float(config.speed),
        seed=int(config.seed),
        dt=config.dt,
        polygons=float(config.polygons),
        q0=park,
        goal=goal,
    )


def elastic_controller(
    arm: PlanarArm,
    goal: NDArray,
    config: EpisodeConfig,
    *,
    fallback: bool = True,
    predict: bool = True,
) -> Replanner:
    """The "elastic" strategy: a strip seeded by the Bezier planner, the global C-space fallback.

    ``fallback=False`` and ``predict=False`` build the benchmark's ablations (no fallback planner;
    strip nodes checked against the current snapshot only, ``StripParams.predict``). Under
    ``config.latency == "measured"`` the plans are made beside the loop (``fallback_mode
    "async"``: the world sees their real time, the tick never waits for them); with "none" or a
    fixed charge inside the tick (``"sync"``: deterministic).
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
        fallback_mode="async" if config.latency == "measured" else "sync",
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
    asynchronous :class:`~elastic.replanner.Replanner`) is given the wall time its background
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
