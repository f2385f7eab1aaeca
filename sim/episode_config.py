"""What determines an episode (:class:`EpisodeConfig`), and the arm and world it describes.

:func:`sim.episode.run_episode` runs one; :class:`sim.loop.EpisodeLoop` and
:class:`sim.results.EpisodeResult` read it. It is validated on construction (every bad value
raises :class:`~elastic.errors.InputError` with what is valid), so a config that exists can be
built: :func:`make_arm` and :func:`make_world` do not fail on it.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from elastic import RESOLUTION_DEG_RANGE
from elastic.errors import InputError, UnknownOptionError
from elastic.geometry.arm import PlanarArm
from sim import arms
from sim.arms import shuttle_ends
from sim.latency import Latency, check_latency
from sim.scenarios import MODES, NEEDS_SPEED
from sim.world import World

MAX_RATE = 1000.0
"""Hz. A tick of the elastic controller costs about 0.5 ms here, and the world steps pymunk 4
times per tick: past 1 kHz a run can no longer keep up with real time for a viewer."""
MAX_SPEED = 50.0
"""Units/s of an obstacle: it crosses the 44-unit box in under a second. Faster obstacles test
no avoidance (the arm's joints move at about 1 rad/s) and tunnel through the walls."""
MAX_TICKS = 100_000_000
"""Ticks of one episode (``duration * rate``): about 12 days at 100 Hz."""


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
        speed: obstacle speed (units/s, in [0, :data:`MAX_SPEED`]; > 0 for the modes of
            :data:`sim.scenarios.NEEDS_SPEED`).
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
        strategy: name of the controller; run_episode knows the names in
            :data:`sim.episode.STRATEGIES`
            (the others are passed as an explicit factory); any label is accepted with one.
        latency: what a controller's computation costs in simulated time (:mod:`sim.latency`):
            "none" (nothing: the world waits), "measured" (the wall time of each step) or a
            fixed number of seconds per step (>= 0). The programs run "measured".
        arm: the robot, a preset of :data:`elastic.geometry.arm.PRESETS` or lengths ``"L1,L2,..."``
            (:mod:`sim.arms`); it shuttles between :func:`sim.arms.shuttle_ends`.
        joint_limits: ``(lo, hi)`` or None per joint (rad); None keeps the arm's own.
        max_joint_accel: every joint's acceleration limit (rad/s^2, > 0), or None (none).
        max_joint_jerk: every joint's jerk limit (rad/s^3, > 0), or None (none).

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
    max_joint_accel: float | None = None
    max_joint_jerk: float | None = None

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
        if self.mode in NEEDS_SPEED and self.speed <= 0:
            raise InputError(f"speed must be > 0 for mode {self.mode!r}, got {self.speed!r}")
        _number(self.polygons, "polygons", "in [0, 1]", lambda v: 0 <= v <= 1)
        _number(self.duration, "duration", "> 0 (simulated s)", lambda v: v > 0)
        _number(self.rate, "rate", f"in (0, {MAX_RATE:g}] (Hz)", lambda v: 0 < v <= MAX_RATE)
        _number(self.max_joint_speed, "max_joint_speed", "> 0 (rad/s)", lambda v: v > 0)
        lo, hi = RESOLUTION_DEG_RANGE
        _number(self.resolution_deg, "resolution_deg", f"in [{lo:g}, {hi:g}] degrees",
                lambda v: lo <= v <= hi)  # fmt: skip
        _number(self.dwell, "dwell", ">= 0 (s)", lambda v: v >= 0)
        for name in ("max_joint_accel", "max_joint_jerk"):
            if getattr(self, name) is not None:
                _number(getattr(self, name), name, "> 0", lambda v: v > 0)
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
    return arms.make_arm(
        config.arm, config.link_radius, config.joint_limits,
        config.max_joint_accel, config.max_joint_jerk,
    )  # fmt: skip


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
