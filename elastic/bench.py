"""``python -m elastic.bench``: tick cost of the elastic strip and the replanning loop.

Grid: strip sizes N (nodes) x obstacle counts M, on the paper's arm ``PlanarArm((10, 7))`` from
``PARK = (pi/2, pi/4)`` to ``GOAL = (3 pi/4, pi/2)``, control period ``dt`` = 1 ms (1 kHz) unless
``--dt-ms`` says otherwise. Scenes (:mod:`elastic._benchscenes`): M seeded circles (radius 0.4-0.8)
orbiting at 1.5 units/s close to the straight joint-space path PARK -> GOAL (inside the strip's
influence distance, so the repulsive forces are active), the same obstacle motion for every N.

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
    ompl_5     ``OmplPlanner(arm, 5.0)``, RRTConnect, set-up + solve + simplify, seeded;
    ompl_1     the same at 1 deg (4-obstacle row only). OMPL only when ompl imports.

Holding the node count near N: the strip's ``bubble_overlap`` is set to 1e-9 (eband's removal of
redundant nodes then never fires: a node is dropped only when its neighbours' bubbles overlap by
``overlap (rho_a + rho_b)``, which needs coincident nodes), ``max_nodes = max(4 N, 40)`` leaves
room for insertions, and the replanner starts a new episode at PARK (its first step untimed) when
its strip falls below ``0.75 N`` nodes or the arm reaches the goal. Reports give each cell's mean
node count as measured after every timed tick.

Targets (computed from the data): with 4 moving obstacles, for each N, ``Replanner.step`` p50 <=
1/10 of OMPL's from-scratch p50 measured in the same cell, and ``Replanner.step`` p99 < 1 ms; the
cost grows no worse than linearly: log-log slopes of p50 against the mean node count (fixed M) and
against M (fixed N), fitted on the largest three points of each line ("tail"; the full-range fit
is reported too), are <= 1.1. Reports: ``<out-dir>/bench-elastic.{md,json,png}``.
"""

from __future__ import annotations

import argparse
import cProfile
import gc
import json
import math
import pstats
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from elastic._benchscenes import (
    ARM,
    GOAL,
    PARK,
    DriftingCircles,
    FixedPlanner,
    ResampledPlanner,
    drifting_circles,
    straight_strip,
)
from elastic.cspace import GlobalPlanner
from elastic.errors import ElasticError, InputError
from elastic.replanner import Replanner
from elastic.strip import ElasticStrip
from sim.bench.report import format_markdown, format_plain, machine_info

NODES: tuple[int, ...] = (10, 20, 50, 100, 200)
OBSTACLES: tuple[int, ...] = (1, 2, 4, 10, 20, 50, 100)
QUICK_NODES: tuple[int, ...] = (10, 50)
QUICK_OBSTACLES: tuple[int, ...] = (1, 4)
PAPER_ROW = 4  # obstacles in the targets' row (and the 1 deg planners)
TICKS, QUICK_TICKS = 300, 40
PLAN_SAMPLES = 20  # from-scratch plans per cell by default (every ticks // PLAN_SAMPLES ticks)
WARMUP = 5
NO_REMOVAL_OVERLAP = 1e-9
RESTART_FRACTION = 0.75
RATIO_TARGET = 10.0
P99_TARGET_US = 1000.0
SLOPE_TARGET = 1.1
TAIL_POINTS = 3
PROFILE_TICKS = 200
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


# ---------------------------------------------------------------------------------------------
# Statistics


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


def loglog_slope(x: Sequence[float], y: Sequence[float]) -> float | None:
    """Least-squares slope of ``log y`` against ``log x`` (None with < 2 usable points)."""
    pts = [(a, b) for a, b in zip(x, y, strict=True) if a and b and a > 0 and b > 0]
    if len(pts) < 2 or len({a for a, _ in pts}) < 2:
        return None
    lx, ly = np.log([a for a, _ in pts]), np.log([b for _, b in pts])
    return float(np.polyfit(lx, ly, 1)[0])


# ---------------------------------------------------------------------------------------------
# One cell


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


def _planner_factory(kind: str) -> Callable[[int], Any]:
    """``seed -> planner`` for one of :data:`PLANNERS`."""
    if kind.startswith("global_"):
        res = float(kind.split("_")[1])
        return lambda seed: GlobalPlanner(ARM, res)
    from elastic.ompl_planner import OmplPlanner

    res = float(kind.split("_")[1])
    return lambda seed: OmplPlanner(ARM, res, planner="RRTConnect", seed=seed)


def _new_replanner(n_nodes: int, max_nodes: int) -> Replanner:
    fallback = ResampledPlanner(GlobalPlanner(ARM), n_nodes)
    return Replanner(
        ARM,
        GOAL,
        FixedPlanner(n_nodes),
        fallback,
        bubble_overlap=NO_REMOVAL_OVERLAP,
        max_nodes=max_nodes,
    )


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
    factories = {k: _planner_factory(k) for k in planners}
    t_strip, t_rep = _Timer(), _Timer()
    t_plan = {k: _Timer() for k in planners}
    fails = dict.fromkeys(planners, 0)
    strip_nodes: list[int] = []
    rep_nodes: list[int] = []
    strip_ok = 0
    modes: dict[str, int] = {}
    episodes, breaks, fallbacks, fallback_ticks = 1, 0, 0, 0
    q = PARK.copy()
    total = warmup + ticks
    sample = 0
    gc.collect()
    for k in range(total):
        timed = k >= warmup
        scene = world.scene(k * dt_s)
        if timed:
            status = t_strip(strip.update, scene, PARK, dt_s)
            strip_nodes.append(status.nodes)
            strip_ok += bool(status.ok)
        else:
            strip.update(scene, PARK, dt_s)
        first = rep.time == 0.0  # the first step plans: never timed
        if timed and not first:
            before = rep.breaks, rep.fallbacks
            cmd = t_rep(rep.step, q, scene, dt_s)
            rep_nodes.append(cmd.status.nodes if cmd.status is not None else 0)
            modes[cmd.mode] = modes.get(cmd.mode, 0) + 1
            breaks += rep.breaks - before[0]
            fallbacks += rep.fallbacks - before[1]
            fallback_ticks += any(e.kind.startswith("fallback") for e in cmd.events)
        else:
            cmd = rep.step(q, scene, dt_s)
        q = cmd.q
        status_r = cmd.status
        if cmd.mode == "goal" or (
            status_r is not None and status_r.nodes < RESTART_FRACTION * n_nodes
        ):
            rep = _new_replanner(n_nodes, max_nodes)
            q = PARK.copy()
            episodes += 1
        if timed and planners and (k - warmup) % plan_every == 0:
            kinds = list(planners)
            shift = sample % len(kinds)
            for kind in kinds[shift:] + kinds[:shift]:
                planner = factories[kind](seed * 100_000 + sample)
                try:
                    t_plan[kind](planner.plan, q, GOAL, scene)
                except ElasticError:
                    fails[kind] += 1
            sample += 1
    out: dict[str, Any] = {
        "obstacles": len(world.radii),
        "nodes": n_nodes,
        "max_nodes": max_nodes,
        "ticks": ticks,
        "strip": {
            **summary(t_strip.wall, t_strip.cpu),
            "mean_nodes": float(np.mean(strip_nodes)),
            "ok_fraction": strip_ok / ticks,
        },
        "replanner": {
            **summary(t_rep.wall, t_rep.cpu),
            "mean_nodes": float(np.mean(rep_nodes)) if rep_nodes else None,
            "modes": modes,
            "episodes": episodes,
            "breaks": breaks,
            "fallbacks": fallbacks,
            "fallback_ticks": fallback_ticks,
        },
        "planners": {
            kind: {
                **summary(t_plan[kind].wall, t_plan[kind].cpu),
                "failures": fails[kind],
                "wall_us": [round(x / 1e3, 1) for x in t_plan[kind].wall],
                "cpu_us": [round(x / 1e3, 1) for x in t_plan[kind].cpu],
            }
            for kind in planners
        },
    }
    return out


# ---------------------------------------------------------------------------------------------
# The grid, targets and slopes


def _cell_key(m: int, n: int) -> str:
    return f"M{m}_N{n}"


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
    """Every cell of ``obstacles x nodes``; returns the results dictionary (JSON-ready)."""
    notes: list[str] = []
    ompl_ok = False
    if use_ompl:
        try:
            from elastic.ompl_planner import import_ompl

            import_ompl()
            ompl_ok = True
        except ImportError as exc:
            notes.append(f"OMPL skipped: {exc}")
    else:
        notes.append("OMPL skipped (--no-ompl)")
    cells: dict[str, Any] = {}
    for m in obstacles:
        world = drifting_circles(m, seed)
        kinds = [
            k
            for k in PLANNERS
            if (ompl_ok or not k.startswith("ompl")) and (m == PAPER_ROW or k not in PAPER_ROW_ONLY)
        ]
        for n in nodes:
            t0 = time.perf_counter()
            cell = run_cell(world, n, ticks, dt_s, kinds, plan_every, seed)
            cells[_cell_key(m, n)] = cell
            s, r = cell["strip"], cell["replanner"]
            progress(
                f"M={m:3d} N={n:3d}: strip p50 {s['p50_us']:8.0f} us, replanner p50 "
                f"{r['p50_us']:8.0f} us ({time.perf_counter() - t0:.1f} s)"
            )
    results: dict[str, Any] = {
        "config": {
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
            "obstacle_speed": 1.5,
            "bubble_overlap": NO_REMOVAL_OVERLAP,
            "restart_fraction": RESTART_FRACTION,
        },
        "machine": machine_info(),
        "cells": cells,
        "notes": notes,
    }
    results["slopes"] = slopes(results)
    results["targets"] = targets(results)
    return results


def _p50(cells: dict[str, Any], m: int, n: int, what: str) -> float | None:
    cell = cells.get(_cell_key(m, n))
    return None if cell is None else cell[what]["p50_us"]


def slopes(results: dict[str, Any]) -> dict[str, Any]:
    """Log-log slopes of p50 vs mean nodes (per M) and vs M (per N), full range and tail."""
    cells = results["cells"]
    nodes, obstacles = results["config"]["nodes"], results["config"]["obstacles"]
    out: dict[str, Any] = {}
    for what in ("strip", "replanner"):
        vs_nodes, vs_obs = {}, {}
        for m in obstacles:
            xs = [cells[_cell_key(m, n)][what]["mean_nodes"] for n in nodes]
            ys = [_p50(cells, m, n, what) for n in nodes]
            vs_nodes[str(m)] = {
                "full": loglog_slope(xs, ys),  # type: ignore[arg-type]
                "tail": loglog_slope(xs[-TAIL_POINTS:], ys[-TAIL_POINTS:]),  # type: ignore[arg-type]
            }
        for n in nodes:
            xs = [float(m) for m in obstacles]
            ys = [_p50(cells, m, n, what) for m in obstacles]
            vs_obs[str(n)] = {
                "full": loglog_slope(xs, ys),  # type: ignore[arg-type]
                "tail": loglog_slope(xs[-TAIL_POINTS:], ys[-TAIL_POINTS:]),  # type: ignore[arg-type]
            }
        out[what] = {"vs_nodes": vs_nodes, "vs_obstacles": vs_obs}
    return out


def targets(results: dict[str, Any]) -> list[dict[str, Any]]:
    """The benchmark's targets, each ``{name, holds (True/False/None), detail}``."""
    cells = results["cells"]
    nodes = results["config"]["nodes"]
    out: list[dict[str, Any]] = []
    row = [n for n in nodes if _cell_key(PAPER_ROW, n) in cells]
    for n in row:
        cell = cells[_cell_key(PAPER_ROW, n)]
        rep = cell["replanner"]
        ompl = cell["planners"].get("ompl_5")
        name = f"M={PAPER_ROW}, N={n}: Replanner.step p50 <= OMPL p50 / {RATIO_TARGET:g}"
        if ompl is None or not ompl["p50_us"]:
            out.append({"name": name, "holds": None, "detail": "OMPL not run", "ratio": None})
        else:
            ratio = ompl["p50_us"] / rep["p50_us"]
            out.append(
                {
                    "name": name,
                    "holds": bool(ratio >= RATIO_TARGET),
                    "ratio": ratio,
                    "detail": f"OMPL 5 deg p50 {ompl['p50_us'] / 1e3:.2f} ms / Replanner.step "
                    f"p50 {rep['p50_us'] / 1e3:.3f} ms = {ratio:.1f}x",
                }
            )
        out.append(
            {
                "name": f"M={PAPER_ROW}, N={n}: Replanner.step p99 < 1 ms",
                "holds": bool(rep["p99_us"] < P99_TARGET_US),
                "detail": f"p99 {rep['p99_us'] / 1e3:.3f} ms (p50 {rep['p50_us'] / 1e3:.3f} ms; "
                f"CPU p99 {rep['cpu_p99_us'] / 1e3:.3f} ms, p50 {rep['cpu_p50_us'] / 1e3:.3f} ms)",
            }
        )
    for what in ("strip", "replanner"):
        sl = results["slopes"][what]
        for axis, label in (("vs_nodes", "nodes at M="), ("vs_obstacles", "obstacles at N=")):
            tails = {k: v["tail"] for k, v in sl[axis].items() if v["tail"] is not None}
            if not tails:
                continue
            worst = max(tails, key=lambda k: tails[k])
            text = ", ".join(f"{k}: {v:.2f}" for k, v in tails.items())
            out.append(
                {
                    "name": f"{LABELS[what]} p50 grows <= linearly in {axis[3:]} "
                    f"(tail log-log slope <= {SLOPE_TARGET})",
                    "holds": bool(tails[worst] <= SLOPE_TARGET),
                    "detail": f"worst {label}{worst}: {tails[worst]:.2f}; all: {text}",
                }
            )
    return out


# ---------------------------------------------------------------------------------------------
# Profiling


def profile_cell(
    m: int, n: int, ticks: int, dt_s: float, seed: int, top: int = 15
) -> dict[str, Any]:
    """cProfile of ``ticks`` Replanner.step calls in cell (m, n); top functions by own time."""
    world = drifting_circles(m, seed)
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


# ---------------------------------------------------------------------------------------------
# Machine information and output


def _us(x: float | None) -> str:
    return "-" if x is None else f"{x:.0f}"


def _ms(x: float | None) -> str:
    return "-" if x is None else f"{x / 1e3:.2f}"


def table(results: dict[str, Any]) -> tuple[list[str], list[list[str]]]:
    """Header and rows of the main table (one row per cell)."""
    head = [
        "M",
        "N",
        "strip nodes",
        "strip p50 us",
        "strip p99 us",
        "strip ok %",
        "step nodes",
        "step p50 us",
        "step p99 us",
        "step cpu p50",
        "fallbacks",
        "global5 p50 ms",
        "ompl5 p50 ms",
        "ompl5/step",
    ]
    rows = []
    for cell in results["cells"].values():
        s, r, p = cell["strip"], cell["replanner"], cell["planners"]
        g = p.get("global_5", {}).get("p50_us")
        o = p.get("ompl_5", {}).get("p50_us")
        ratio = "-" if o is None or not r["p50_us"] else f"{o / r['p50_us']:.1f}"
        rows.append(
            [
                str(cell["obstacles"]),
                str(cell["nodes"]),
                f"{s['mean_nodes']:.1f}",
                _us(s["p50_us"]),
                _us(s["p99_us"]),
                f"{100 * s['ok_fraction']:.0f}",
                "-" if r["mean_nodes"] is None else f"{r['mean_nodes']:.1f}",
                _us(r["p50_us"]),
                _us(r["p99_us"]),
                _us(r.get("cpu_p50_us")),
                str(r["fallback_ticks"]),
                _ms(g),
                _ms(o),
                ratio,
            ]
        )
    return head, rows


def planner_table(results: dict[str, Any]) -> tuple[list[str], list[list[str]]]:
    """From-scratch planners pooled over the cells of each obstacle count (all N)."""
    head = ["M", "planner", "runs", "failures", "p50 ms", "p99 ms", "cpu p50 ms"]
    rows = []
    for m in results["config"]["obstacles"]:
        for kind in PLANNERS:
            wall: list[float] = []
            cpu: list[float] = []
            fails = 0
            for cell in results["cells"].values():
                entry = cell["planners"].get(kind)
                if cell["obstacles"] != m or entry is None:
                    continue
                wall += entry["wall_us"]
                cpu += entry["cpu_us"]
                fails += entry["failures"]
            if not wall:
                continue
            rows.append(
                [
                    str(m),
                    LABELS[kind],
                    str(len(wall)),
                    str(fails),
                    _ms(float(np.percentile(wall, 50))),
                    _ms(float(np.percentile(wall, 99))),
                    _ms(float(np.percentile(cpu, 50))),
                ]
            )
    return head, rows


def report_text(results: dict[str, Any], markdown: bool) -> str:
    """The report: set-up, main table, planners, slopes, targets, profile, notes."""
    fmt = format_markdown if markdown else format_plain
    h = "## " if markdown else ""
    cfg, mach = results["config"], results["machine"]
    out: list[str] = []
    if markdown:
        out += ["# Tick cost of the elastic strip and the replanning loop", ""]
        out += [f"Command: `{cfg.get('command', 'python -m elastic.bench')}`", ""]
    out += [
        f"Machine: {mach['cpu']} ({mach['cpu_count']} CPUs, 1-min load {mach['load_1min_at_start']}"
        f" at start), {mach['platform']}; Python {mach['python']}, numpy {mach['numpy']}, "
        f"OMPL {mach['ompl']}; {mach['date']}, commit {mach['git_commit']}"
        + (
            f" with uncommitted {', '.join(mach['git_modified'])}"
            if mach.get("git_modified")
            else ""
        )
        + ".",
        f"Arm PlanarArm((10, 7)), PARK {np.round(cfg['park'], 4).tolist()} -> GOAL "
        f"{np.round(cfg['goal'], 4).tolist()}; dt = {cfg['dt_s'] * 1e3:g} ms; {cfg['ticks']} "
        f"timed ticks per cell after {cfg['warmup']} untimed; circles at "
        f"{cfg['obstacle_speed']} units/s near the path; seed {cfg['seed']}; from-scratch plans "
        f"every {cfg['plan_every']} ticks. Times: wall (perf_counter_ns) unless 'cpu'.",
        "Node count held by bubble_overlap = 1e-9 (no removal), max_nodes = max(4 N, 40), "
        "replanner restarts at PARK below 0.75 N nodes; 'nodes' columns are measured means.",
        "",
        f"{h}Per cell (strip: robot held at PARK; step: the arm follows the commands)",
        "",
        fmt(*table(results)),
        "",
        f"{h}From-scratch replanning q_now -> GOAL (pooled over the N cells of each M)",
        "",
        fmt(*planner_table(results)),
        "",
        f"{h}Log-log slopes of p50 (tail = largest {TAIL_POINTS} points; full = all)",
        "",
    ]
    for what in ("strip", "replanner"):
        sl = results["slopes"][what]
        for axis in ("vs_nodes", "vs_obstacles"):
            key = "M" if axis == "vs_nodes" else "N"
            parts = [
                f"{key}={k}: tail {_slope(v['tail'])}, full {_slope(v['full'])}"
                for k, v in sl[axis].items()
            ]
            line = f"{LABELS[what]} {axis.replace('_', ' ')}: " + "; ".join(parts)
            out.append(("- " if markdown else "") + line)
    out += ["", f"{h}Targets", ""]
    word = {True: "PASS", False: "MISS", None: "n/a"}
    out += [
        ("- " if markdown else "") + f"[{word[t['holds']]}] {t['name']}: {t['detail']}"
        for t in results["targets"]
    ]
    prof = results.get("profile")
    if prof:
        out += [
            "",
            f"{h}Profile: Replanner.step, M={prof['obstacles']}, N={prof['nodes']}, "
            f"{prof['ticks']} ticks under cProfile (own time per tick)",
            "",
        ]
        rows = [
            [
                r["function"],
                f"{r['calls_per_tick']:.1f}",
                f"{r['own_us_per_tick']:.0f}",
                f"{r['cum_us_per_tick']:.0f}",
            ]
            for r in prof["top_own"]
        ]
        out.append(fmt(["function", "calls/tick", "own us/tick", "cum us/tick"], rows))
    if results["notes"]:
        out += ["", f"{h}Notes", ""]
        out += [("- " if markdown else "") + n for n in results["notes"]]
    return "\n".join(out) + "\n"


def _slope(x: float | None) -> str:
    return "-" if x is None else f"{x:.2f}"


def plot(results: dict[str, Any], path: Path) -> Path:
    """p50 (solid) and p99 (dashed) against mean node count, one colour per M, log-log."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cfg = results["config"]
    fig, axes = plt.subplots(1, 3, figsize=(17, 5))
    cmap = plt.get_cmap("viridis")
    obstacles = cfg["obstacles"]
    for ax, what in zip(axes[:2], ("strip", "replanner"), strict=True):
        for i, m in enumerate(obstacles):
            color = cmap(i / max(1, len(obstacles) - 1))
            cells = [c for c in results["cells"].values() if c["obstacles"] == m]
            x = [c[what]["mean_nodes"] or np.nan for c in cells]
            ax.plot(x, [c[what]["p50_us"] for c in cells], "o-", color=color, label=f"M={m} p50")
            ax.plot(x, [c[what]["p99_us"] for c in cells], "--", color=color, alpha=0.6)
        ax.axhline(1000.0, color="red", lw=0.8, ls=":", label="1 ms")
        ax.set(xscale="log", yscale="log", xlabel="mean nodes", ylabel="us per call")
        ax.set_title(f"{LABELS[what]} (p50 solid, p99 dashed)")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=7, ncol=2)
    ax = axes[2]
    _head, rows = planner_table(results)
    for kind, marker in zip(PLANNERS, "osD^", strict=True):
        pts = [(int(r[0]), float(r[4])) for r in rows if r[1] == LABELS[kind]]
        if pts:
            ax.plot(*zip(*pts, strict=True), marker=marker, label=LABELS[kind])
    for n in cfg["nodes"]:
        pts = [
            (c["obstacles"], c["replanner"]["p50_us"] / 1e3)
            for c in results["cells"].values()
            if c["nodes"] == n
        ]
        ax.plot(*zip(*pts, strict=True), ":", color="gray", alpha=0.7)
    ax.plot([], [], ":", color="gray", label="Replanner.step p50 (each N)")
    ax.set(xscale="log", yscale="log", xlabel="obstacles M", ylabel="ms per call")
    ax.set_title("from-scratch replanning vs Replanner.step (p50)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    fig.suptitle(
        f"elastic.bench: dt {cfg['dt_s'] * 1e3:g} ms, {cfg['ticks']} ticks/cell, "
        f"{results['machine']['cpu']}",
        fontsize=9,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


# ---------------------------------------------------------------------------------------------
# Command line


def _int_list(text: str, name: str) -> tuple[int, ...]:
    try:
        values = tuple(int(v) for v in text.split(",") if v.strip())
    except ValueError as exc:
        raise InputError(f"--{name} must be comma-separated integers, got {text!r}") from exc
    if not values or min(values) < (2 if name == "nodes" else 1):
        raise InputError(f"--{name} needs positive integers (nodes >= 2), got {text!r}")
    return values


def _parse(argv: Sequence[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(prog="python -m elastic.bench", description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="small grid (N 10,50; M 1,4), 40 ticks")
    ap.add_argument("--ticks", type=int, default=None, help=f"timed ticks per cell ({TICKS})")
    ap.add_argument("--seed", type=int, default=0, help="scene and OMPL seed (0)")
    ap.add_argument("--no-ompl", action="store_true", help="skip the OMPL baselines")
    ap.add_argument("--out-dir", default="logs", help="where the reports go (logs)")
    ap.add_argument("--json", default=None, help="JSON path (<out-dir>/bench-elastic.json)")
    ap.add_argument("--nodes", default=None, help="comma-separated strip sizes")
    ap.add_argument("--obstacles", default=None, help="comma-separated obstacle counts")
    ap.add_argument("--dt-ms", type=float, default=1.0, help="control period in ms (1)")
    ap.add_argument(
        "--plan-every",
        type=int,
        default=None,
        help=f"ticks between from-scratch plans (ticks // {PLAN_SAMPLES})",
    )
    ap.add_argument("--no-plots", action="store_true", help="skip the matplotlib figure")
    ap.add_argument("--no-profile", action="store_true", help="do not profile when a target misses")
    return ap.parse_args(argv)


def main(argv: Sequence[str] | None = None) -> int:
    """The command-line program; returns the exit status."""
    args = _parse(argv)
    ticks = args.ticks if args.ticks is not None else (QUICK_TICKS if args.quick else TICKS)
    if ticks < 1:
        raise InputError(f"--ticks must be >= 1, got {ticks}")
    if not (math.isfinite(args.dt_ms) and args.dt_ms > 0):
        raise InputError(f"--dt-ms must be > 0, got {args.dt_ms}")
    nodes = _int_list(args.nodes, "nodes") if args.nodes else (QUICK_NODES if args.quick else NODES)
    obstacles = (
        _int_list(args.obstacles, "obstacles")
        if args.obstacles
        else (QUICK_OBSTACLES if args.quick else OBSTACLES)
    )
    plan_every = args.plan_every or max(1, ticks // PLAN_SAMPLES)
    out_dir = Path(args.out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)

    def progress(line: str) -> None:
        print(line, file=sys.stderr, flush=True)

    dt_s = args.dt_ms / 1e3
    results = run(nodes, obstacles, ticks, dt_s, args.seed, not args.no_ompl, plan_every, progress)
    results["config"]["command"] = "python -m elastic.bench " + " ".join(
        sys.argv[1:] if argv is None else list(argv)
    )
    missed = [t for t in results["targets"] if t["holds"] is False]
    if missed and not args.no_profile:
        n_prof = 50 if 50 in nodes else nodes[len(nodes) // 2]
        m_prof = PAPER_ROW if PAPER_ROW in obstacles else obstacles[-1]
        results["profile"] = profile_cell(m_prof, n_prof, PROFILE_TICKS, dt_s, args.seed)
    png = out_dir / "bench-elastic.png"
    if not args.no_plots:
        try:
            plot(results, png)
        except ImportError as exc:
            results["notes"].append(f"plot skipped: matplotlib missing ({exc})")
    json_path = Path(args.json) if args.json else out_dir / "bench-elastic.json"
    json_path.parent.mkdir(parents=True, exist_ok=True)
    json_path.write_text(json.dumps(results, indent=1, allow_nan=False))
    md = out_dir / "bench-elastic.md"
    md.write_text(report_text(results, markdown=True))
    print(report_text(results, markdown=False))
    print(f"wrote {json_path} and {md}" + ("" if args.no_plots else f" (plot {png})"))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
