"""The tick benchmark's measurement: the strip's and the replanner's tick cost, timed per cell.

Grid: strip sizes N (nodes) x obstacle counts M, on the paper's arm from PARK to GOAL, control
period ``dt`` = 1 ms (1 kHz) unless told otherwise. Scenes (:mod:`sim.bench.tick.scenes`): M
seeded circles (radius 0.4-0.8) orbiting at :data:`OBSTACLE_SPEED` units/s close to the straight
joint-space path PARK -> GOAL (inside the strip's influence distance, so the repulsive forces are
active), the same obstacle motion for every N.

Per cell ``(M, N)``, ``warmup`` untimed ticks, then ``ticks`` timed ticks at scene times
``t_k = k dt``; in every tick, in this order, each timed with ``time.perf_counter_ns`` (wall) and
``time.thread_time_ns`` (CPU of this thread) around the call alone:

    strip      ``ElasticStrip.update(scene_k, PARK, dt)``: a strip built on the straight line
               resampled to exactly N rows; the robot is held at PARK, so no node is passed;
    replanner  ``Replanner.step(q_k, scene_k, dt)``, ``q_{k+1} = command.q`` (the arm moves);
               initial planner: the same N-row straight line; fallback: ``GlobalPlanner``
               (default method, 5 deg) resampled to about N rows; fallback ticks are included;

and every ``plan_every``-th tick, replanning from scratch ``q_k -> GOAL`` on ``scene_k`` (planners
constructed outside the timer; the order rotates every sample):

    global_5   ``GlobalPlanner(arm)``, default method "auto", 5 deg;
    global_1   the same at 1 deg (4-obstacle row only);
    ompl_5     ``OmplPlanner(arm, 5.0)``, RRTConnect, set-up + solve + simplify, seeded, with
               its fastest honest check (:mod:`elastic.planners.ompl_check`,
               ``motion_check="certified"``);
    ompl_1     the same at 1 deg (4-obstacle row only). OMPL only when ompl imports.

Holding the node count near N: the strip's ``bubble_overlap`` is set to 1e-9 (eband's removal of
redundant nodes then never fires: a node is dropped only when its neighbours' bubbles overlap by
``overlap (rho_a + rho_b)``, which needs coincident nodes), ``max_nodes = max(4 N, 40)`` leaves
room for insertions, and the replanner starts a new episode at PARK (its first step untimed) when
its strip falls below ``0.75 N`` nodes or the arm reaches the goal. Each cell reports its mean
node count as measured after every timed tick.
"""

from __future__ import annotations

import cProfile
import gc
import pstats
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bezier.paper import ARM, GOAL, PARK
from elastic.control.replanner import Replanner
from elastic.errors import ElasticError
from elastic.geometry.scene import Scene
from elastic.params import StripParams
from elastic.planners.global_planner import GlobalPlanner
from elastic.strip.elastic_strip import ElasticStrip
from sim.bench.report import machine_info
from sim.bench.tick.scenes import (
    DriftingCircles,
    FixedPlanner,
    ResampledPlanner,
    drifting_circles,
    straight_strip,
)

NODES: tuple[int, ...] = (10, 20, 50, 100, 200)
OBSTACLES: tuple[int, ...] = (1, 2, 4, 10, 20, 50, 100)
QUICK_NODES: tuple[int, ...] = (10, 50)
QUICK_OBSTACLES: tuple[int, ...] = (1, 4)
PAPER_ROW = 4  # obstacles in the targets' row (and the 1 deg planners)
TICKS, QUICK_TICKS = 300, 40
PLAN_SAMPLES = 20  # from-scratch plans per cell by default (every ticks // PLAN_SAMPLES ticks)
WARMUP = 5
OBSTACLE_SPEED = 1.5  # units/s
NO_REMOVAL_OVERLAP = 1e-9
RESTART_FRACTION = 0.75
PROFILE_TICKS = 200
# Events of a tick in which the fallback planner ran (goal_occupied: it ran and the goal was taken).
FALLBACK_KINDS = ("fallback_planned", "fallback_failed", "goal_occupied")
PLANNERS: tuple[str, ...] = ("global_5", "global_1", "ompl_5", "ompl_1")
PAPER_ROW_ONLY = ("global_1", "ompl_1")
LABELS = {
    "strip": "ElasticStrip.update",
    "replanner": "Replanner.step",
    "global_5": "GlobalPlanner 5 deg",
    "global_1": "GlobalPlanner 1 deg",
    "ompl_5": "OMPL RRTConnect 5 deg",
    "ompl_1": "OMPL RRTConnect 1 deg",
}


def cell_key(m: int, n: int) -> str:
    """The key of cell (M obstacles, N nodes) in ``results["cells"]``."""
    return f"M{m}_N{n}"


def summary(wall_ns: Sequence[int], cpu_ns: Sequence[int]) -> dict[str, Any]:
    """p50/p99/mean/max of wall times and p50/p99 of CPU times, in microseconds."""
    if not wall_ns:
        return {"n": 0, "p50_us": None, "p99_us": None, "mean_us": None, "max_us": None}
    w = np.asarray(wall_ns, float) / 1e3
    c = np.asarray(cpu_ns, float) / 1e3
    return {
        "n": len(w),
        "p50_us": float(np.percentile(w, 50)),
        "p99_us": float(np.percentile(w, 99)),
        "mean_us": float(w.mean()),
        "max_us": float(w.max()),
        "cpu_p50_us": float(np.percentile(c, 50)),
        "cpu_p99_us": float(np.percentile(c, 99)),
    }


class _Timer:
    """Collects wall and CPU nanoseconds of timed calls."""

    def __init__(self) -> None:
        self.wall: list[int] = []
        self.cpu: list[int] = []

    def __call__(self, fn: Callable[..., Any], *args: Any) -> Any:
        c0 = time.thread_time_ns()
        t0 = time.perf_counter_ns()
        out = fn(*args)
        t1 = time.perf_counter_ns()
        c1 = time.thread_time_ns()
        self.wall.append(t1 - t0)
        self.cpu.append(c1 - c0)
        return out

    def summary(self) -> dict[str, Any]:
        return summary(self.wall, self.cpu)


def _planner_factory(kind: str) -> Callable[[int], Any]:
    """``seed -> planner`` for one of :data:`PLANNERS`."""
    res = float(kind.split("_")[1])
    if kind.startswith("global_"):
        return lambda seed: GlobalPlanner(ARM, res)
    from elastic.planners.ompl_planner import OmplPlanner

    return lambda seed: OmplPlanner(
        ARM, res, planner="RRTConnect", seed=seed, motion_check="certified"
    )


def _new_replanner(n_nodes: int, max_nodes: int) -> Replanner:
    fallback = ResampledPlanner(GlobalPlanner(ARM), n_nodes)
    return Replanner(
        ARM,
        GOAL,
        FixedPlanner(n_nodes),
        fallback,
        strip=StripParams(bubble_overlap=NO_REMOVAL_OVERLAP, max_nodes=max_nodes),
    )


@dataclass
class _ReplannerLog:
    """The replanner's side of a cell: its timer, node counts, modes and counters."""

    timer: _Timer = field(default_factory=_Timer)
    nodes: list[int] = field(default_factory=list)
    modes: dict[str, int] = field(default_factory=dict)
    episodes: int = 1
    breaks: int = 0
    fallbacks: int = 0
    fallback_ticks: int = 0

    def timed_step(self, rep: Replanner, q: NDArray, scene: Scene, dt_s: float) -> Any:
        before = rep.breaks, rep.fallbacks
        cmd = self.timer(rep.step, q, scene, dt_s)
        self.nodes.append(cmd.status.nodes if cmd.status is not None else 0)
        self.modes[cmd.mode] = self.modes.get(cmd.mode, 0) + 1
        self.breaks += rep.breaks - before[0]
        self.fallbacks += rep.fallbacks - before[1]
        self.fallback_ticks += any(e.kind in FALLBACK_KINDS for e in cmd.events)
        return cmd

    def result(self) -> dict[str, Any]:
        return {
            **self.timer.summary(),
            "mean_nodes": float(np.mean(self.nodes)) if self.nodes else None,
            "modes": self.modes,
            "episodes": self.episodes,
            "breaks": self.breaks,
            "fallbacks": self.fallbacks,
            "fallback_ticks": self.fallback_ticks,
        }


class _PlannerLog:
    """The from-scratch planners of a cell: one timer and failure count per kind."""

    def __init__(self, kinds: Sequence[str], seed: int) -> None:
        self.kinds = list(kinds)
        self.seed = seed
        self.samples = 0
        self.factories = {k: _planner_factory(k) for k in self.kinds}
        self.timers = {k: _Timer() for k in self.kinds}
        self.failures = dict.fromkeys(self.kinds, 0)

    def sample(self, q: NDArray, scene: Scene) -> None:
        """Every planner once from ``q`` to GOAL, in an order that rotates every sample."""
        shift = self.samples % len(self.kinds)
        for kind in self.kinds[shift:] + self.kinds[:shift]:
            planner = self.factories[kind](self.seed * 100_000 + self.samples)
            try:
                self.timers[kind](planner.plan, q, GOAL, scene)
            except ElasticError:
                self.failures[kind] += 1
        self.samples += 1

    def result(self) -> dict[str, Any]:
        return {
            kind: {
                **self.timers[kind].summary(),
                "failures": self.failures[kind],
                "wall_us": [round(x / 1e3, 1) for x in self.timers[kind].wall],
                "cpu_us": [round(x / 1e3, 1) for x in self.timers[kind].cpu],
            }
            for kind in self.kinds
        }


def run_cell(
    world: DriftingCircles,
    n_nodes: int,
    ticks: int,
    dt_s: float,
    planners: Sequence[str],
    plan_every: int,
    seed: int,
    warmup: int = WARMUP,
) -> dict[str, Any]:
    """Time ``ticks`` ticks of one cell (module docstring); returns its JSON entry."""
    max_nodes = max(4 * n_nodes, 40)
    strip = ElasticStrip(
        ARM,
        straight_strip(PARK, GOAL, n_nodes),
        bubble_overlap=NO_REMOVAL_OVERLAP,
        max_nodes=max_nodes,
    )
    rep = _new_replanner(n_nodes, max_nodes)
    t_strip, strip_nodes, strip_ok = _Timer(), [], 0
    rlog, plog = _ReplannerLog(), _PlannerLog(planners, seed)
    q = PARK.copy()
    gc.collect()
    for k in range(warmup + ticks):
        timed = k >= warmup
        scene = world.scene(k * dt_s)
        if timed:
            status = t_strip(strip.update, scene, PARK, dt_s)
            strip_nodes.append(status.nodes)
            strip_ok += bool(status.ok)
        else:
            strip.update(scene, PARK, dt_s)
        first = rep.time == 0.0  # the first step plans: never timed
        cmd = (
            rlog.timed_step(rep, q, scene, dt_s)
            if timed and not first
            else rep.step(q, scene, dt_s)
        )
        q = cmd.q
        if cmd.mode == "goal" or (
            cmd.status is not None and cmd.status.nodes < RESTART_FRACTION * n_nodes
        ):
            rep, q = _new_replanner(n_nodes, max_nodes), PARK.copy()
            rlog.episodes += 1
        if timed and planners and (k - warmup) % plan_every == 0:
            plog.sample(q, scene)
    return {
        "obstacles": len(world.radii),
        "nodes": n_nodes,
        "max_nodes": max_nodes,
        "ticks": ticks,
        "strip": {
            **t_strip.summary(),
            "mean_nodes": float(np.mean(strip_nodes)),
            "ok_fraction": strip_ok / ticks,
        },
        "replanner": rlog.result(),
        "planners": plog.result(),
    }


def _ompl_usable(use_ompl: bool, notes: list[str]) -> bool:
    """Whether the OMPL baselines run (a note says why not)."""
    if not use_ompl:
        notes.append("OMPL skipped (--no-ompl)")
        return False
    try:
        from elastic.planners.ompl_planner import import_ompl

        import_ompl()
    except ImportError as exc:
        notes.append(f"OMPL skipped: {exc}")
        return False
    return True


def run(
    nodes: Sequence[int],
    obstacles: Sequence[int],
    ticks: int,
    dt_s: float,
    seed: int,
    use_ompl: bool,
    plan_every: int,
    progress: Callable[[str], None] = lambda line: None,
) -> dict[str, Any]:
    """Every cell of ``obstacles x nodes``; the results (JSON-ready: ``config``, ``machine``,
    ``cells``, ``notes``; :func:`sim.bench.tick.analysis.analyse` adds slopes and targets)."""
    notes: list[str] = []
    ompl_ok = _ompl_usable(use_ompl, notes)
    cells: dict[str, Any] = {}
    for m in obstacles:
        world = drifting_circles(m, seed, speed=OBSTACLE_SPEED)
        kinds = [
            k
            for k in PLANNERS
            if (ompl_ok or not k.startswith("ompl")) and (m == PAPER_ROW or k not in PAPER_ROW_ONLY)
        ]
        for n in nodes:
            t0 = time.perf_counter()
            cells[cell_key(m, n)] = cell = run_cell(world, n, ticks, dt_s, kinds, plan_every, seed)
            s, r = cell["strip"], cell["replanner"]
            progress(
                f"M={m:3d} N={n:3d}: strip p50 {s['p50_us']:8.0f} us, replanner p50 "
                f"{r['p50_us']:8.0f} us ({time.perf_counter() - t0:.1f} s)"
            )
    config = {
        "nodes": list(nodes),
        "obstacles": list(obstacles),
        "ticks": ticks,
        "warmup": WARMUP,
        "dt_s": dt_s,
        "seed": seed,
        "plan_every": plan_every,
        "ompl": ompl_ok,
        "arm": {"lengths": ARM.lengths.tolist(), "link_radius": ARM.link_radius},
        "park": PARK.tolist(),
        "goal": GOAL.tolist(),
        "obstacle_speed": OBSTACLE_SPEED,
        "bubble_overlap": NO_REMOVAL_OVERLAP,
        "restart_fraction": RESTART_FRACTION,
    }
    return {"config": config, "machine": machine_info(), "cells": cells, "notes": notes}


def profile_cell(
    m: int, n: int, ticks: int, dt_s: float, seed: int, top: int = 15
) -> dict[str, Any]:
    """cProfile of ``ticks`` Replanner.step calls in cell (m, n); top functions by own time."""
    world = drifting_circles(m, seed, speed=OBSTACLE_SPEED)
    rep = _new_replanner(n, max(4 * n, 40))
    q = PARK.copy()
    q = rep.step(q, world.scene(0.0), dt_s).q
    prof = cProfile.Profile()
    prof.enable()
    for k in range(1, ticks + 1):
        q = rep.step(q, world.scene(k * dt_s), dt_s).q
    prof.disable()
    stats = pstats.Stats(prof)
    rows = []
    for (file, line, func), (_cc, ncalls, tottime, cumtime, _callers) in stats.stats.items():  # type: ignore[attr-defined]
        rows.append(
            {
                "function": f"{Path(file).name}:{line}({func})",
                "calls_per_tick": ncalls / ticks,
                "own_us_per_tick": tottime / ticks * 1e6,
                "cum_us_per_tick": cumtime / ticks * 1e6,
            }
        )
    rows.sort(key=lambda r: -r["own_us_per_tick"])
    return {"obstacles": m, "nodes": n, "ticks": ticks, "top_own": rows[:top]}
