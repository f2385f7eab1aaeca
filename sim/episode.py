"""One episode of the shuttle task: the loop shared by ``python -m sim.dynamic`` and the benchmark.

The paper's arm (lengths (10, 7), base at the origin) starts at PARK in a :class:`~sim.world.World`
and shuttles PARK -> GOAL -> PARK ...; every leg gets a new controller from
``controller_factory(arm, goal, config)``. Each control tick (``dt = 1 / config.rate`` s of
simulated time):

1. the controller perceives ``scene = world.snapshot()`` (geometry and velocities only);
2. ``command = controller.step(q_now, scene, dt)``; ``tick_ms`` is the wall time of this call;
3. ``world.step(command.q, command.qdot)`` moves the links and the obstacles; pymunk is the
   ground truth, every link-obstacle touch is a contact;
4. the recorder (if any) logs the tick; the progress callback (if any) gets a :class:`Progress`.

When the controller is ``done`` (at its goal) and the arm has rested ``dwell`` s, the next leg
starts toward the other end (``legs`` legs in all, 0 = until ``duration``). The clearance metric
is the clearance at ``q_now`` against the snapshot the controller saw, taken from
``command.clearance`` when the command carries a finite one (the :class:`Replanner` computes it
anyway) and from ``scene.clearance`` otherwise; the final state is measured once at the end.

Everything except the wall-clock fields (``wall_seconds``, ``tick_ms``) is a deterministic
function of the :class:`EpisodeConfig`. ``run_episode`` never prints; Ctrl-C ends the loop and
returns the partial result with ``interrupted=True``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bezier.paper import ARM, GOAL, PARK
from bezier.planner import BezierPlanner
from elastic.angles import wrap_angle
from elastic.arm import PlanarArm
from elastic.cspace import GlobalPlanner
from elastic.errors import InputError, UnknownOptionError
from elastic.replanner import Replanner
from sim.controller import EpisodeEvent
from sim.scenarios import MODES
from sim.world import Contact, World

COUNTERS: tuple[str, ...] = ("breaks", "fallbacks", "fallback_failures", "evasions", "holds")
PROGRESS_HZ = 20.0  # progress callbacks per second of simulated time

ControllerFactory = Callable[[PlanarArm, NDArray, "EpisodeConfig"], Any]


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
        speed: obstacle speed (units/s, >= 0; > 0 for "crossing").
        polygons: fraction of obstacles that are convex polygons, in [0, 1].
        seed: seed of the obstacle layout (integer >= 0).
        duration: simulated seconds (> 0); the episode has ``round(duration * rate)`` ticks.
        rate: control rate (Hz, > 0).
        max_joint_speed: joint speed limit (rad/s, > 0).
        link_radius: half-width of the links (units, >= 0).
        resolution_deg: planner resolution (degrees, in (0, 180)).
        legs: legs to run (integer >= 0; 0 = until ``duration``).
        dwell: rest at a goal before the next leg (s, >= 0).
        strategy: name of the controller; run_episode knows the names in :data:`STRATEGIES`
            (see :func:`register_strategy`); any label is accepted with an explicit factory.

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
    link_radius: float = 0.1
    resolution_deg: float = 5.0
    legs: int = 0
    dwell: float = 0.5
    strategy: str = "elastic"

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise UnknownOptionError("obstacle mode", self.mode, MODES)
        for name in ("n_obstacles", "seed", "legs"):
            v = getattr(self, name)
            if not _is_int(v) or v < 0:
                raise InputError(f"{name} must be an integer >= 0, got {v!r}")
        _number(self.speed, "speed", ">= 0", lambda v: v >= 0)
        if self.mode == "crossing" and self.speed <= 0:
            raise InputError(f"speed must be > 0 for mode 'crossing', got {self.speed!r}")
        _number(self.polygons, "polygons", "in [0, 1]", lambda v: 0 <= v <= 1)
        _number(self.duration, "duration", "> 0 (simulated s)", lambda v: v > 0)
        _number(self.rate, "rate", "> 0 (Hz)", lambda v: v > 0)
        _number(self.max_joint_speed, "max_joint_speed", "> 0 (rad/s)", lambda v: v > 0)
        _number(self.link_radius, "link_radius", ">= 0", lambda v: v >= 0)
        _number(self.resolution_deg, "resolution_deg", "in (0, 180) degrees", lambda v: 0 < v < 180)
        _number(self.dwell, "dwell", ">= 0 (s)", lambda v: v >= 0)
        if self.n_ticks < 1:
            raise InputError(
                f"duration * rate must give at least one tick, got {self.duration!r} s at "
                f"{self.rate!r} Hz"
            )
        if not isinstance(self.strategy, str) or not self.strategy:
            raise InputError(f"strategy must be a non-empty str, got {self.strategy!r}")

    @property
    def dt(self) -> float:
        """Control period ``1 / rate`` (s)."""
        return 1.0 / float(self.rate)

    @property
    def n_ticks(self) -> int:
        """Ticks of a full episode: ``round(duration * rate)``."""
        return round(float(self.duration) * float(self.rate))


@dataclass(frozen=True)
class Progress:
    """What a progress callback sees (times in s)."""

    tick: int  # ticks done
    n_ticks: int  # ticks of the full episode
    sim_time: float
    wall_time: float
    legs_completed: int
    contacts: int
    min_clearance: float

    @property
    def fraction(self) -> float:
        """Ticks done / ticks planned, in [0, 1]."""
        return min(1.0, self.tick / self.n_ticks)


@dataclass
class EpisodeResult:
    """The metrics of one episode.

    Attributes:
        config: the episode's configuration.
        ticks: control ticks run.
        sim_seconds: simulated time (s).
        wall_seconds: wall time of the loop (s; wall clock).
        goals_reached: legs whose goal was reached (the first arrival of each leg).
        legs: legs started.
        contacts: link-obstacle touches reported by pymunk (ground truth).
        contact_events: the :class:`~sim.world.Contact` records (time, link, obstacle, point,
            depth).
        strip_breaks, fallbacks, fallback_failures, evasions, holds: the controllers' counters
            summed over the legs (0 for a counter a controller lacks).
        min_clearance: smallest clearance of the arm at a tick (units; +inf without obstacles).
        tick_ms: ``(ticks,)`` wall time of each ``controller.step`` (ms; wall clock).
        time_to_goal: simulated seconds from the start of each completed leg to its arrival.
        path_length: executed joint-space path length ``sum |wrap_angle(q_{k+1} - q_k)|_2`` (rad).
        interrupted: the loop was stopped by Ctrl-C.
    """

    config: EpisodeConfig
    ticks: int = 0
    sim_seconds: float = 0.0
    wall_seconds: float = 0.0
    goals_reached: int = 0
    legs: int = 0
    contacts: int = 0
    contact_events: list[Contact] = field(default_factory=list)
    strip_breaks: int = 0
    fallbacks: int = 0
    fallback_failures: int = 0
    evasions: int = 0
    holds: int = 0
    min_clearance: float = math.inf
    tick_ms: NDArray = field(default_factory=lambda: np.zeros(0))
    time_to_goal: list[float] = field(default_factory=list)
    path_length: float = 0.0
    interrupted: bool = False

    WALL_FIELDS = ("wall_seconds", "tick_ms")  # the only fields that depend on the wall clock

    def tick_ms_percentile(self, p: float) -> float:
        """The ``p``-th percentile of ``tick_ms`` (nan for an empty run)."""
        return float(np.percentile(self.tick_ms, p)) if len(self.tick_ms) else math.nan

    @property
    def realtime_factor(self) -> float:
        """Simulated seconds per wall second (nan before any tick)."""
        return self.sim_seconds / self.wall_seconds if self.wall_seconds > 0 else math.nan

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready dict of the metrics (non-finite floats become None)."""
        out: dict[str, Any] = {
            "strategy": self.config.strategy,
            "contacts": self.contacts,
            "goals_reached": self.goals_reached,
            "legs": self.legs,
            "strip_breaks": self.strip_breaks,
            "fallbacks": self.fallbacks,
            "fallback_failures": self.fallback_failures,
            "evasions": self.evasions,
            "holds": self.holds,
            "min_clearance": _finite(self.min_clearance),
            "ticks": self.ticks,
            "tick_ms_p50": _finite(self.tick_ms_percentile(50)),
            "tick_ms_p99": _finite(self.tick_ms_percentile(99)),
            "tick_ms_max": _finite(float(self.tick_ms.max()) if len(self.tick_ms) else math.nan),
            "sim_seconds": self.sim_seconds,
            "wall_seconds": self.wall_seconds,
            "realtime_factor": _finite(self.realtime_factor),
            "time_to_goal": list(self.time_to_goal),
            "path_length": self.path_length,
            "interrupted": self.interrupted,
            "contact_events": [
                {
                    "time": c.time,
                    "link": c.link,
                    "obstacle": c.obstacle,
                    "point": [_finite(float(x)) for x in c.point],
                    "depth": c.depth,
                }
                for c in self.contact_events
            ],
            "config": asdict(self.config),
        }
        return out


def _finite(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


def make_arm(config: EpisodeConfig) -> PlanarArm:
    """The paper's arm with the configured link radius."""
    return PlanarArm(ARM.lengths.tolist(), link_radius=float(config.link_radius))


def make_world(config: EpisodeConfig, arm: PlanarArm | None = None) -> World:
    """The episode's world (starts with the arm at PARK)."""
    return World(
        make_arm(config) if arm is None else arm,
        mode=config.mode,
        n_obstacles=int(config.n_obstacles),
        speed=float(config.speed),
        seed=int(config.seed),
        dt=config.dt,
        polygons=float(config.polygons),
        q0=PARK,
        goal=GOAL,
    )


def elastic_controller(arm: PlanarArm, goal: NDArray, config: EpisodeConfig) -> Replanner:
    """The "elastic" strategy: a strip seeded by the Bezier planner, the global C-space fallback."""
    res = float(config.resolution_deg)
    return Replanner(
        arm,
        goal,
        BezierPlanner(arm, resolution_deg=res),
        GlobalPlanner(arm, resolution_deg=res),
        float(config.max_joint_speed),
    )


STRATEGIES: dict[str, ControllerFactory] = {"elastic": elastic_controller}


def register_strategy(name: str, factory: ControllerFactory) -> None:
    """Make ``run_episode`` build ``factory``'s controllers for ``config.strategy == name``."""
    if not isinstance(name, str) or not name:
        raise InputError(f"strategy name must be a non-empty str, got {name!r}")
    if not callable(factory):
        raise InputError(f"strategy factory must be callable, got {factory!r}")
    STRATEGIES[name] = factory


def run_episode(
    config: EpisodeConfig,
    *,
    controller_factory: ControllerFactory | None = None,
    recorder: Any = None,
    progress: Callable[[Progress], None] | None = None,
    realtime: bool = False,
) -> EpisodeResult:
    """Run one episode (see the module docstring); returns its :class:`EpisodeResult`.

    Args:
        config: the episode.
        controller_factory: ``(arm, goal (n,), config) -> controller`` with
            ``.step(q_now, scene, dt) -> command`` (``.q``, ``.qdot``, ``.events``; optional
            ``.clearance``), ``.done`` and optional counters :data:`COUNTERS` and ``.strip``.
            Default: ``STRATEGIES[config.strategy]``.
        recorder: a :class:`sim.record.Recorder` (or None). One built without a world gets this
            episode's world attached (static geometry logged). It is flushed, not closed: the
            caller owns it.
        progress: called with a :class:`Progress` about :data:`PROGRESS_HZ` times per simulated
            second and once at the end.
        realtime: pace the loop so simulated time does not run ahead of the wall clock.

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
    if recorder is not None and recorder.world is None:
        recorder.attach(world)
    dt, n_ticks = config.dt, config.n_ticks
    ends = (np.array(GOAL, dtype=float), np.array(PARK, dtype=float))
    every = max(1, round(config.rate / PROGRESS_HZ))

    result = EpisodeResult(config)
    tick_ms = np.zeros(n_ticks)
    leg, leg_start, arrived, rested = 0, 0.0, False, 0.0
    ctrl = controller_factory(arm, ends[0], config)
    result.legs = 1
    counts = dict.fromkeys(COUNTERS, 0)
    min_clear = math.inf
    path_length = 0.0
    scene = world.snapshot()
    q_now = world.q
    k = 0
    start = time.perf_counter()

    def report() -> None:
        if progress is not None:
            progress(
                Progress(
                    k,
                    n_ticks,
                    world.time,
                    time.perf_counter() - start,
                    result.goals_reached,
                    len(world.contacts),
                    min_clear,
                )
            )

    def count(c: Any) -> None:
        for name in COUNTERS:
            counts[name] += int(getattr(c, name, 0))

    try:
        while k < n_ticks:
            t_tick = world.time
            t0 = time.perf_counter()
            cmd = ctrl.step(q_now, scene, dt)
            tick_ms[k] = 1e3 * (time.perf_counter() - t0)
            clear = getattr(cmd, "clearance", None)
            if clear is None or not math.isfinite(clear):
                clear = float(scene.clearance(arm, q_now))
            min_clear = min(min_clear, clear)
            world.step(cmd.q, cmd.qdot)
            q_next = world.q
            dq = wrap_angle(q_next - q_now)
            path_length += math.sqrt(float(dq @ dq))
            q_now = q_next
            scene = world.snapshot()
            events: list[Any] = list(cmd.events)
            if not arrived and any(e.kind == "goal_reached" for e in events):
                arrived = True
                result.goals_reached += 1
                result.time_to_goal.append(t_tick - leg_start)
            done = bool(ctrl.done)
            strip = getattr(ctrl, "strip", None)
            rested = rested + dt if done else 0.0
            k += 1
            finished = done and rested >= config.dwell
            last_leg = config.legs > 0 and leg + 1 >= config.legs
            if finished and not last_leg:
                count(ctrl)
                leg += 1
                ctrl = controller_factory(arm, ends[leg % 2], config)
                result.legs += 1
                leg_start, arrived, rested = world.time, False, 0.0
                to = "GOAL" if leg % 2 == 0 else "PARK"
                events.append(EpisodeEvent("leg", f"leg {leg}: toward {to}"))
            if recorder is not None:
                recorder.log_tick(
                    k - 1,
                    world.time,
                    q_now,
                    strip=strip,
                    events=events,
                    metrics={"min_clearance": clear, "tick_ms": tick_ms[k - 1]},
                )
            if k % every == 0:
                report()
            if finished and last_leg:
                break
            if realtime:
                lag = world.time - (time.perf_counter() - start)
                if lag > 0:
                    time.sleep(lag)
    except KeyboardInterrupt:
        result.interrupted = True
    finally:
        count(ctrl)
        result.wall_seconds = time.perf_counter() - start
    if len(scene):
        min_clear = min(min_clear, float(scene.clearance(arm, q_now)))
    result.ticks = k
    result.sim_seconds = world.time
    result.tick_ms = tick_ms[:k]
    result.min_clearance = min_clear
    result.path_length = path_length
    result.contact_events = list(world.contacts)
    result.contacts = len(world.contacts)
    result.strip_breaks = counts["breaks"]
    for name in COUNTERS[1:]:
        setattr(result, name, counts[name])
    report()
    if recorder is not None:
        recorder.flush()
    return result
