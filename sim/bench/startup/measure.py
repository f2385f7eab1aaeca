"""The start-up figures (issue 19, points 4 and 5): fresh processes with the kernel cache as it
is and with an empty one (:mod:`sim.bench.startup.probe`), and the plan worker's round trips.

Round trips: one replanner-like plan service (``fallback_mode="process"``, the Bezier planner at
the demo's 5 degrees, :func:`elastic.control.plan_service.make_planning`) is asked for ``requests``
plans, one at a time, each from PARK to GOAL on a snapshot of a moving world (seeds ``0..``, the
world stepped 0.25 s between requests); per request the wall time from ``submit`` to the outcome
in hand (the round trip), the plan's own time in the worker, and their difference (the overhead:
pickling, the pipe, the strip the worker builds on the plan and its pickling back).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from sim.bench.report import machine_info

CACHES = ("as is", "empty")


def _probe(seed: int, cache_dir: str | None) -> dict[str, Any]:
    env = dict(os.environ)
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = cache_dir
    out = subprocess.run(
        [sys.executable, "-m", "sim.bench.startup.probe", str(seed)],
        capture_output=True, text=True, env=env, timeout=1800, check=False,
    )  # fmt: skip
    if out.returncode != 0:
        raise RuntimeError(f"the probe failed: {out.stderr.strip().splitlines()[-1:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def round_trips(requests: int) -> dict[str, list[float]]:
    """``{"round_trip_s", "plan_s", "overhead_s"}``, one value per request, in order."""
    from bezier.planner import BezierPlanner
    from elastic.control.plan_service import make_planning
    from elastic.control.planning import PlanRequest, StripFactory
    from elastic.params import StripParams
    from sim.arms import shuttle_ends
    from sim.episode import EpisodeConfig, make_arm, make_world

    cfg = EpisodeConfig(mode="moving", seed=0)
    arm = make_arm(cfg)
    park, goal = shuttle_ends(cfg.arm, arm)
    planner = BezierPlanner(arm, resolution_deg=cfg.resolution_deg)
    service = make_planning({"planner": planner}, arm, "process", StripFactory(StripParams(), 1.0))
    worlds = [make_world(EpisodeConfig(mode="moving", seed=s), arm) for s in range(4)]
    out: dict[str, list[float]] = {"round_trip_s": [], "plan_s": [], "overhead_s": []}
    try:
        for i in range(requests):
            world = worlds[i % len(worlds)]
            for _ in range(25):
                world.step(world.q, None)
            scene = world.snapshot()
            t = time.perf_counter()
            service.submit(PlanRequest(i + 1, "planner", park, goal, scene, 0.0, t, True))
            service.catch_up(600.0)  # blocks on the pipe until the outcome is back
            wall = time.perf_counter() - t
            got = service.poll(1e9)
            assert got is not None
            out["round_trip_s"].append(wall)
            out["plan_s"].append(got[1].seconds)
            out["overhead_s"].append(wall - got[1].seconds)
    finally:
        service.close()
    return out


def run(
    repeats: int, empty_repeats: int, requests: int, progress: Callable[[str], None] = print
) -> dict[str, Any]:
    """Every figure of the report, JSON-ready."""
    res: dict[str, Any] = {
        "machine": machine_info(), "repeats": repeats, "empty_repeats": empty_repeats,
        "requests": requests, "probes": {},
    }  # fmt: skip
    for cache in CACHES:
        runs = []
        for r in range(repeats if cache == "as is" else empty_repeats):
            progress(f"probe {r + 1}, kernel cache {cache}")
            if cache == "empty":
                with tempfile.TemporaryDirectory(prefix="numba-empty-") as d:
                    runs.append(_probe(r, d))
            else:
                runs.append(_probe(r, None))
        res["probes"][cache] = runs
    progress(f"{requests} plan requests to a worker process")
    res["round_trips"] = round_trips(requests)
    return res


def quantiles(values: list[float]) -> dict[str, float]:
    """``{"first", "p50", "p99", "max"}`` of ``values`` (the first request's, and all of them)."""
    a = np.asarray(values, dtype=float)
    return {"first": float(a[0]), "p50": float(np.median(a)),
            "p99": float(np.quantile(a, 0.99)), "max": float(a.max())}  # fmt: skip
