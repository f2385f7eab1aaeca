"""The OMPL benchmark's measurement: every check and planner on every scene, timed beside Bezier.

Queries: the paper's four scenes (:data:`bezier.paper.SCENARIOS`, PARK -> GOAL), on three of
which the straight joint-space line is free, and ``blocked`` seeded random queries of
:func:`sim.bench.success.random_query` (1-6 circles and convex polygons, a random start and goal
on one elbow branch) kept only when the straight line between them collides (``certify_path``
fails) and the complete grid planner solves them at the resolution: queries a planner must plan
for, and every planner can solve.

Methods (:func:`methods`): ``bezier`` (ours, the reference of the ratios); ``check:<name>``,
OMPL RRT-Connect + simplify with each check of :mod:`sim.bench.ompl.checks`; and
``planner:<name>``, each planner of :data:`PLANNER_ROWS` with OmplPlanner's default check
(``certified``; ``discrete`` for the KPIECE family,
:data:`elastic.planners.ompl_planner.DISCRETE_ONLY`).
In every repeat every method plans every query, interleaved so all see the same load, OMPL
seeded with the repeat; planners are built outside the timer, afresh for each run. A run that
raises :class:`~elastic.errors.PlanningError` is a failure.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bezier import paper
from bezier.planner import BezierPlanner
from elastic.errors import PlanningError
from elastic.geometry.scene import Scene
from elastic.planners.certify import certify_path
from elastic.planners.global_planner import GlobalPlanner
from elastic.planners.ompl_planner import DISCRETE_ONLY, OmplPlanner
from sim.bench.ompl.checks import CHECKS, planner_with_check
from sim.bench.report import machine_info
from sim.bench.success import random_query

PLANNER_ROWS: tuple[tuple[str, bool], ...] = (
    ("RRTConnect", True),
    ("RRTConnect", False),
    ("RRT", True),
    ("PRM", True),
    ("BITstar", True),
    ("RRTstar", True),
    ("KPIECE1", True),
    ("BKPIECE1", True),
    ("LBKPIECE1", True),
)
"""``(planner, simplify)`` rows of the planners table: what a user of OMPL would try."""

REFERENCE = "bezier"
Factory = Callable[[int], Any]


def planner_key(name: str, simplify: bool) -> str:
    """The method key of a planners-table row; RRT-Connect + simplify is ``check:certified``."""
    if name == "RRTConnect" and simplify:
        return "check:certified"
    return f"planner:{name}" + ("" if simplify else ":raw")


def methods(resolution_deg: float, time_limit: float) -> dict[str, Factory]:
    """``key -> (repeat -> planner)`` for every method of the run."""
    arm = paper.ARM
    out: dict[str, Factory] = {REFERENCE: lambda rep: BezierPlanner(arm, resolution_deg)}
    for check in CHECKS:
        out[f"check:{check}"] = lambda rep, c=check: planner_with_check(  # type: ignore[misc]
            c, arm, resolution_deg, time_limit=time_limit, seed=rep
        )
    for name, simplify in PLANNER_ROWS:
        key = planner_key(name, simplify)
        if key in out:
            continue
        mc = "discrete" if name in DISCRETE_ONLY else "certified"
        out[key] = lambda rep, n=name, s=simplify, m=mc: OmplPlanner(  # type: ignore[misc]
            arm,
            resolution_deg,
            planner=n,
            simplify=s,
            motion_check=m,
            time_limit=time_limit,
            seed=rep,
        )
    return out


Query = tuple[NDArray, NDArray, Scene]
"""``(start, goal, scene)``."""


def queries(blocked: int, seed: int, resolution_deg: float) -> dict[str, Query]:
    """The paper's scenes (PARK -> GOAL) and ``blocked`` random queries (``b0``, ``b1``, ...)."""
    park, goal = np.array(paper.PARK), np.array(paper.GOAL)
    out: dict[str, Query] = {name: (park, goal, s) for name, s in paper.SCENARIOS.items()}
    rng = np.random.default_rng(seed)
    grid = GlobalPlanner(paper.ARM, resolution_deg, method="grid")
    while len(out) < len(paper.SCENARIOS) + blocked:
        start, end, scene = random_query(rng, paper.ARM, paper_pair=False)
        if certify_path(paper.ARM, scene, np.stack((start, end))).ok:
            continue  # the straight line is free: nothing to plan
        try:
            grid.plan(start, end, scene)
        except PlanningError:
            continue
        out[f"b{len(out) - len(paper.SCENARIOS)}"] = (start, end, scene)
    return out


def _path_rad(configs: np.ndarray) -> float:
    """Joint-space length of a path ``(N, n)``: the sum of ``|q_{j+1} - q_j|`` (rad)."""
    return float(np.linalg.norm(np.diff(configs, axis=0), axis=1).sum())


def _time_one(planner: Any, query: Query) -> tuple[float, float, float | str]:
    """``(wall s, cpu s, path rad, or the error's first words when it failed)`` of one plan."""
    c0, t0 = time.process_time(), time.perf_counter()
    try:
        out: float | str = _path_rad(planner.plan(*query).configs)
    except PlanningError as exc:
        out = " ".join(str(exc).split()[:8])
    return time.perf_counter() - t0, time.process_time() - c0, out


def run(
    repeats: int,
    resolution_deg: float,
    blocked: int,
    seed: int,
    time_limit: float,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Time every method on every query ``repeats`` times; the JSON-ready results."""
    machine = machine_info()  # the load at the start
    factories = methods(resolution_deg, time_limit)
    world = queries(blocked, seed, resolution_deg)
    runs: dict[str, dict[str, dict[str, list[Any]]]] = {
        m: {s: {"wall_s": [], "cpu_s": [], "path_rad": [], "errors": []} for s in world}
        for m in factories
    }
    keys = list(factories)
    for rep in range(repeats):
        for name, query in world.items():
            order = keys[rep % len(keys) :] + keys[: rep % len(keys)]  # rotate who goes first
            for key in order:
                wall, cpu, out = _time_one(factories[key](rep), query)
                cell = runs[key][name]
                cell["wall_s"].append(wall)
                cell["cpu_s"].append(cpu)
                cell["path_rad"].append(out if isinstance(out, float) else None)
                if isinstance(out, str):
                    cell["errors"].append(out)
        if progress is not None:
            progress(f"repeat {rep + 1}/{repeats} done")
    return {
        "repeats": repeats,
        "resolution_deg": resolution_deg,
        "blocked_queries": blocked,
        "seed": seed,
        "time_limit_s": time_limit,
        "scenes": list(world),
        "endpoints": {k: [q[0].tolist(), q[1].tolist()] for k, q in world.items()},
        "checks": list(CHECKS),
        "planner_rows": [[n, s, planner_key(n, s)] for n, s in PLANNER_ROWS],
        "cells": {m: {s: _cell(c) for s, c in by_scene.items()} for m, by_scene in runs.items()},
        "machine": machine,
    }


def _cell(runs: dict[str, list[Any]]) -> dict[str, Any]:
    """Medians of one method on one scene (times of every run; paths of the successes)."""
    paths = [p for p in runs["path_rad"] if p is not None]
    return {
        "wall_median_s": float(np.median(runs["wall_s"])),
        "cpu_median_s": float(np.median(runs["cpu_s"])),
        "successes": len(paths),
        "runs": len(runs["path_rad"]),
        "path_rad_median": float(np.median(paths)) if paths else None,
        **runs,
        "errors": sorted(set(runs["errors"])),
    }


def median_over(cells: dict[str, Any], names: list[str], field: str) -> float:
    """The median of ``cells[name][field]`` over ``names`` (NaN when none is finite)."""
    vals = [cells[n][field] for n in names if cells[n][field] is not None]
    finite = [float(v) for v in vals if math.isfinite(float(v))]
    return float(np.median(finite)) if finite else math.nan
