"""The campaign's grid and its episodes: one :class:`Job` per strategy and episode, run by
:func:`run_job` in any process.

An episode is the fixed shuttle PARK -> GOAL -> PARK (:data:`LEGS` = 2) within ``duration``
simulated seconds (default :data:`DURATION`; unobstructed the two legs take about 2.2 s with the
dwell). It is a *success* when both legs reach their goal and pymunk reports no contact. Every
strategy meets the same layouts: episode ``i`` of a cell has seed ``seed + i``.
"""

from __future__ import annotations

import math
import re
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from elastic.errors import InputError
from sim.bench.campaign.dynamics import dynamics_name, parse_dynamics
from sim.bench.campaign.schema import DEFAULT_ARM, DEFAULT_DYNAMICS, arm_of, dynamics_of
from sim.bench.strategies import Factory, control_interval, make_factory
from sim.episode import EpisodeConfig, EpisodeResult, make_world, run_episode
from sim.latency import PROGRAM_LATENCY, Latency

DEFAULT_COUNTS: tuple[int, ...] = (2, 4, 6, 8)
DEFAULT_SPEEDS: tuple[float, ...] = (0.5, 1.0, 2.0, 3.0)
DEFAULT_MODES: tuple[str, ...] = ("moving", "crossing", "mixed")
QUICK_COUNTS: tuple[int, ...] = (2, 6)
QUICK_SPEEDS: tuple[float, ...] = (1.0, 2.0)
QUICK_MODES: tuple[str, ...] = ("moving", "crossing")
FAMILIES: dict[str, tuple[tuple[int, ...], tuple[float, ...]]] = {
    "dense": ((10, 12, 14), (1.5, 2.5, 3.5)),
    "waits": ((1, 3), (1.0, 2.0)),
}  # the families' own (counts, speeds): they replace the grid's for these modes
LEGS = 2
DURATION = 10.0  # simulated s per episode


@dataclass(frozen=True)
class Job:
    """One episode of the campaign: ``index`` orders the results, whatever order they finish in."""

    index: int
    strategy: str
    config: EpisodeConfig

    def fields(self) -> dict[str, Any]:
        """What names this episode in its record: ``index``, ``strategy`` and the layout
        (:func:`layout_fields`)."""
        return {"index": self.index, "strategy": self.strategy, **layout_fields(self.config)}


def layout_fields(config: EpisodeConfig) -> dict[str, Any]:
    """An episode's layout as record keys: ``arm``, ``dynamics``, ``mode``, ``count``, ``speed``,
    ``seed``
    (:mod:`sim.bench.campaign.schema`)."""
    return {
        "arm": config.arm,
        "dynamics": dynamics_name(config),
        "mode": config.mode,
        "count": config.n_obstacles,
        "speed": config.speed,
        "seed": config.seed,
    }


def episode_configs(
    modes: Sequence[str],
    counts: Sequence[int],
    speeds: Sequence[float],
    episodes: int,
    seed: int,
    base: EpisodeConfig,
    arms: Sequence[str] = ("paper",),
    dynamics: Sequence[str] = (DEFAULT_DYNAMICS,),
) -> list[EpisodeConfig]:
    """The grid's episodes: mode x count x speed x ``episodes`` seeds ``seed, seed + 1, ...``;
    a mode of :data:`FAMILIES` runs its own counts and speeds instead of ``counts`` and
    ``speeds``; every cell once per arm of ``arms`` (presets, :mod:`sim.arms`) and per
    dynamics of ``dynamics`` (:mod:`sim.bench.campaign.dynamics`; InputError for a bad name)."""
    limits = [parse_dynamics(d) for d in dynamics]
    cells = [
        (a, m, n, v, acc, jerk)
        for acc, jerk in limits
        for a in arms
        for m in modes
        for n in FAMILIES.get(m, (counts, speeds))[0]
        for v in FAMILIES.get(m, (counts, speeds))[1]
    ]
    fields: list[dict[str, Any]] = [
        {"arm": a, "mode": m, "n_obstacles": int(n), "speed": float(v), "seed": seed + i,
         "max_joint_accel": acc, "max_joint_jerk": jerk}
        for a, m, n, v, acc, jerk in cells
        for i in range(episodes)
    ]  # fmt: skip
    return [replace(base, **f) for f in fields]


def reproduce(r: dict[str, Any], duration: float, latency: Latency = PROGRAM_LATENCY) -> str:
    """The ``sim.dynamic`` command line that replays the ``elastic`` episode of record ``r``."""
    flag = "" if latency == PROGRAM_LATENCY else f" --latency {latency}"
    arm = arm_of(r)
    flag += "" if arm == DEFAULT_ARM else f" --arm {arm}"
    accel, jerk = parse_dynamics(dynamics_of(r))
    flag += "" if accel is None else f" --max-joint-accel {accel:g}"
    flag += "" if jerk is None else f" --max-joint-jerk {jerk:g}"
    return (
        f"python -m sim.dynamic --obstacles {r['mode']} --n {r['count']} "
        f"--speed {r['speed']:g} --seed {r['seed']} --legs {LEGS} --duration {duration:g}" + flag
    )


def feasible(configs: Sequence[EpisodeConfig]) -> tuple[list[EpisodeConfig], dict[str, str]]:
    """The configs whose world can be built, and why the others cannot (by cell label).

    Layouts are rejection-sampled (:mod:`sim.scenarios`): e.g. 8 ``crossing`` obstacles may not
    fit. Building a world takes milliseconds, so this runs before any episode is submitted.
    """
    ok, bad = [], {}
    for c in configs:
        try:
            make_world(c)
        except InputError as exc:
            bad[f"{c.mode} n={c.n_obstacles} v={c.speed:g} seed={c.seed}"] = str(exc)
            continue
        ok.append(c)
    return ok, bad


_CONFIG = re.compile(r"\[[^\]]*\]")
_DECIMAL = re.compile(r"-?\d+\.\d+(?:e[-+]?\d+)?")


def reason_class(reason: str) -> str:
    """``reason`` with its configurations and decimal numbers elided, so reasons can be counted:
    ``"goal configuration [2.35, 1.57] is in collision: clearance -0.4 <= margin 0.0"`` becomes
    ``"goal configuration [...] is in collision: clearance x <= margin x"``."""
    return _DECIMAL.sub("x", _CONFIG.sub("[...]", reason))


class _Probe:
    """Wraps a controller: counts its modes, event kinds and break reasons, keeps its plan times."""

    def __init__(self, inner: Any, log: dict[str, Any]) -> None:
        self._inner = inner
        self._log = log

    def step(self, q_now: Any, scene: Any, dt: float) -> Any:
        cmd = self._inner.step(q_now, scene, dt)
        self._log["modes"].append(str(getattr(cmd, "mode", "?")))
        speed = float(np.max(np.abs(np.asarray(cmd.q) - np.asarray(q_now)))) / dt
        self._log["joint_speed_max"] = max(self._log["joint_speed_max"], speed)
        for e in cmd.events:
            self._log["events"][e.kind] += 1
            if e.kind in ("strip_broken", "fallback_failed") and e.reason:
                self._log["reasons"][f"{e.kind}: {reason_class(e.reason)}"] += 1
        return cmd

    def __getattr__(self, name: str) -> Any:
        return getattr(self._inner, name)


def run_job(job: Job, factory: Factory | None = None) -> dict[str, Any]:
    """Run one episode; a picklable record (wall-clock keys: ``wall_seconds``, ``tick_ms*``).

    Runs in a worker process; it needs nothing but ``job`` (and ``factory``, the controller
    factory, when it is not the registry's for ``job.strategy``, e.g. a strategy being tuned).
    Controllers with a ``close()`` are closed by :func:`~sim.episode.run_episode` when their leg
    or the episode ends (through :class:`_Probe`), and those with ``diagnostics()`` fill
    ``record["diagnostics"]`` (:func:`merge_diagnostics`).

    Raises:
        KeyboardInterrupt: Ctrl-C stopped the episode early (a partial episode is no result).
    """
    inner = make_factory(job.strategy) if factory is None else factory
    log: dict[str, Any] = {
        "modes": [],
        "events": Counter(),
        "reasons": Counter(),
        "joint_speed_max": 0.0,
    }
    controllers: list[Any] = []

    def probed(arm: Any, goal: Any, config: EpisodeConfig) -> Any:
        ctrl = inner(arm, goal, config)
        controllers.append(ctrl)
        return _Probe(ctrl, log)

    config = replace(job.config, strategy=job.strategy)
    own = getattr(inner, "latency", None)  # a strategy that computes nothing in the episode
    if own is not None:
        config = replace(config, latency=own)
    res = run_episode(config, controller_factory=probed)
    if res.interrupted:
        raise KeyboardInterrupt(f"episode {job.index} interrupted at t = {res.sim_seconds:g} s")
    plan_ms = [x for c in controllers for x in getattr(c, "plan_ms", [])]
    tick_ms = plan_ms if control_interval(job.strategy) is not None else res.tick_ms.tolist()
    record = _record(job, res, log, tick_ms)
    extra = getattr(inner, "record_fields", None)  # a factory's own fields (the oracle's verdict)
    if extra is not None:
        record.update(extra())
    diagnostics = [c.diagnostics() for c in controllers if hasattr(c, "diagnostics")]
    if diagnostics:
        record["diagnostics"] = merge_diagnostics(diagnostics)
    return record


def merge_diagnostics(per_leg: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """One episode's diagnostics from its controllers' (one per leg): numbers summed (those named
    ``max_*`` maximised), lists concatenated."""
    out: dict[str, Any] = {}
    for d in per_leg:
        for k, v in d.items():
            if k not in out:
                out[k] = list(v) if isinstance(v, list) else v
            elif isinstance(v, list):
                out[k] += v
            else:
                out[k] = max(out[k], v) if k.startswith("max_") else out[k] + v
    return out


def _contact_modes(res: EpisodeResult, modes: list[str], dt: float) -> list[str]:
    """The controller's mode at the tick of each contact."""
    return [
        modes[min(len(modes) - 1, max(0, math.ceil(c.time / dt - 1e-9) - 1))]
        for c in res.contact_events
    ]


def _record(
    job: Job, res: EpisodeResult, log: dict[str, Any], tick_ms: list[float]
) -> dict[str, Any]:
    """The JSON record of one finished episode (its keys: :mod:`sim.bench.campaign.schema`)."""
    cfg = job.config
    modes: list[str] = log["modes"]
    contact_modes = _contact_modes(res, modes, cfg.dt)
    first = res.contact_events[0] if res.contact_events else None
    arrived = len(res.time_to_goal) >= LEGS
    return {
        **job.fields(),
        "success": bool(res.goals_reached >= LEGS and res.contacts == 0 and not res.interrupted),
        "goals_reached": res.goals_reached,
        "contacts": res.contacts,
        "first_contact": None
        if first is None
        else {
            "time": round(first.time, 6),
            "link": first.link,
            "obstacle": first.obstacle,
            "controller_mode": contact_modes[0],
        },
        "contact_modes": dict(Counter(contact_modes)),
        "time_to_goal": round(sum(res.time_to_goal), 9) if arrived else None,
        "leg_times": [round(t, 9) for t in res.time_to_goal],
        "path_length": res.path_length,
        "min_clearance": res.min_clearance if math.isfinite(res.min_clearance) else None,
        "sim_seconds": res.sim_seconds,
        "ticks": res.ticks,
        "strip_breaks": res.strip_breaks,
        "fallbacks": res.fallbacks,
        "fallback_failures": res.fallback_failures,
        "evasions": res.evasions,
        "holds": res.holds,
        "limit_violations": res.limit_violations,
        "self_collisions": res.self_collisions,
        "accel_violations": res.accel_violations,
        "jerk_violations": res.jerk_violations,
        "mode_ticks": dict(sorted(Counter(modes).items())),
        "joint_speed_max": log["joint_speed_max"],
        "events": dict(sorted(log["events"].items())),
        "reasons": dict(sorted(log["reasons"].items())),
        "tick_ms": tick_ms,
        "tick_ms_all": res.tick_ms.tolist(),
        "wall_seconds": res.wall_seconds,
    }
