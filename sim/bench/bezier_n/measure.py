"""The n-link Bezier benchmark's measurement: Bezier and OMPL RRT-Connect on the same queries.

Arms (:func:`arm_for`): issue 12's presets ``"3link"`` and ``"5link"`` and issue 20's ``"7link"``
from ``elastic.geometry.arm.PRESETS``.

Queries (:func:`queries`): seeded, per arm; four discs with centres at 0.45 to 0.95 of the reach
from the base and radii 0.03 to 0.1 of it; a start and a goal uniform in ``(-pi, pi]^n``, both
clear, whose straight joint line collides (``certify_path`` fails: there is something to plan),
and which OMPL RRT-Connect solves within ``solvable_limit`` s (seed 0, outside the timing: the
queries are feasible, as far as a probabilistically complete planner can tell). The filter uses
OMPL, so it can only favour OMPL.

Methods: ``bezier``, :class:`bezier.planner.BezierPlanner` (improved variant) at the resolution;
``ompl``, :class:`elastic.planners.ompl_planner.OmplPlanner` RRT-Connect + simplify with its
default, fair
callback (:mod:`elastic.planners.ompl_check`: a closed-form scalar clearance per state, the scalar
bubble
certificate per motion), seeded with the repeat, ``time_limit`` s. Both plan every query in
every repeat, interleaved (who goes first alternates), planners built outside the timer. A run
that raises :class:`~elastic.errors.PlanningError` is a failure, timed. The compiled kernels are
warmed up before the first timed run.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from bezier.planner import BezierPlanner
from elastic.errors import PlanningError
from elastic.geometry.arm import PRESETS, PlanarArm
from elastic.geometry.scene import Circle, Scene
from elastic.planners.certify import certify_path
from elastic.planners.ompl_planner import OmplPlanner
from sim.bench.report import machine_info

ARMS: tuple[str, ...] = ("3link", "5link", "7link")
"""The preset arms measured (``elastic.geometry.arm.PRESETS``)."""
METHODS: tuple[str, ...] = ("bezier", "ompl")
OBSTACLES = 4

Query = tuple[np.ndarray, np.ndarray, Scene]


def arm_for(name: str) -> PlanarArm:
    """The preset arm ``name`` (``elastic.geometry.arm.PRESETS``)."""
    return PRESETS[name]


def _scene(rng: np.random.Generator, reach: float) -> Scene:
    rad = rng.uniform(0.45 * reach, 0.95 * reach, OBSTACLES)
    ang = rng.uniform(-np.pi, np.pi, OBSTACLES)
    size = rng.uniform(0.03 * reach, 0.1 * reach, OBSTACLES)
    return Scene(
        Circle((r * np.cos(a), r * np.sin(a)), s) for r, a, s in zip(rad, ang, size, strict=True)
    )


def queries(
    arm: PlanarArm, count: int, seed: int, resolution_deg: float, solvable_limit: float
) -> list[Query]:
    """``count`` seeded queries for ``arm`` (module docstring); gives up after 50 x count draws."""
    rng = np.random.default_rng(seed)
    reach = float(arm.lengths.sum())
    out: list[Query] = []
    oracle = OmplPlanner(arm, resolution_deg, time_limit=solvable_limit, seed=0)
    for _ in range(50 * count):
        if len(out) == count:
            break
        scene = _scene(rng, reach)
        q0, q1 = rng.uniform(-np.pi, np.pi, (2, arm.n))
        if not np.all(scene.clearance(arm, np.stack((q0, q1))) > 0):
            continue
        if certify_path(arm, scene, np.stack((q0, q1))).ok:
            continue
        try:
            oracle.plan(q0, q1, scene)
        except PlanningError:
            continue
        out.append((q0, q1, scene))
    return out


def _time_one(planner: Any, query: Query) -> tuple[float, bool, str]:
    """``(wall s, succeeded, the error's first words)`` of one plan."""
    t0 = time.perf_counter()
    try:
        planner.plan(*query)
        ok, why = True, ""
    except PlanningError as exc:
        ok, why = False, " ".join(str(exc).split()[:10])
    return time.perf_counter() - t0, ok, why


def _factories(
    arm: PlanarArm, resolution_deg: float, time_limit: float
) -> dict[str, Callable[[int], Any]]:
    return {
        "bezier": lambda rep: BezierPlanner(arm, resolution_deg),
        "ompl": lambda rep: OmplPlanner(arm, resolution_deg, time_limit=time_limit, seed=rep),
    }


def run(
    arm_names: tuple[str, ...],
    repeats: int,
    count: int,
    seed: int,
    resolution_deg: float,
    time_limit: float,
    solvable_limit: float,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Time both methods on every query of every arm ``repeats`` times; JSON-ready results."""
    machine = machine_info()
    arms: dict[str, Any] = {}
    for name in arm_names:
        arm = arm_for(name)
        world = queries(arm, count, seed, resolution_deg, solvable_limit)
        factories = _factories(arm, resolution_deg, time_limit)
        for q in world[:1]:  # compile / load the kernels outside the timing
            _time_one(factories["bezier"](0), q)
        cells: dict[str, list[dict[str, list[Any]]]] = {
            m: [{"wall_s": [], "ok": [], "errors": []} for _ in world] for m in METHODS
        }
        for rep in range(repeats):
            for i, query in enumerate(world):
                order = METHODS if (rep + i) % 2 == 0 else METHODS[::-1]
                for m in order:
                    wall, ok, why = _time_one(factories[m](rep), query)
                    cell = cells[m][i]
                    cell["wall_s"].append(wall)
                    cell["ok"].append(ok)
                    if why:
                        cell["errors"].append(why)
            if progress is not None:
                progress(f"{name}: repeat {rep + 1}/{repeats} done")
        arms[name] = {
            "lengths": arm.lengths.tolist(),
            "queries": len(world),
            "endpoints": [[q[0].tolist(), q[1].tolist()] for q in world],
            "cells": {
                m: [
                    {
                        **c,
                        "median_s": float(np.median(c["wall_s"])),
                        "errors": sorted(set(c["errors"])),
                    }
                    for c in cells[m]
                ]
                for m in METHODS
            },
        }
    return {
        "repeats": repeats,
        "queries_per_arm": count,
        "seed": seed,
        "resolution_deg": resolution_deg,
        "time_limit_s": time_limit,
        "solvable_limit_s": solvable_limit,
        "obstacles": OBSTACLES,
        "arms": arms,
        "machine": machine,
    }


def summary(arm_result: dict[str, Any]) -> dict[str, Any]:
    """Per method: median over the queries of the per-query medians (s), successes; the ratio
    Bezier / OMPL as the median over the queries of the ratio of the medians."""
    cells = arm_result["cells"]
    out: dict[str, Any] = {}
    for m in METHODS:
        med = [c["median_s"] for c in cells[m]]
        out[m] = {
            "median_s": float(np.median(med)) if med else float("nan"),
            "successes": int(sum(sum(c["ok"]) for c in cells[m])),
            "runs": int(sum(len(c["ok"]) for c in cells[m])),
        }
    ratios = [
        b["median_s"] / o["median_s"] for b, o in zip(cells["bezier"], cells["ompl"], strict=True)
    ]
    out["ratio"] = float(np.median(ratios)) if ratios else float("nan")
    return out
