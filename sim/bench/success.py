"""``python -m sim.bench.success``: the planners' success rates on seeded random scenes.

Each scene holds 1-6 obstacles (circles, and convex polygons with probability 0.3 each) of
radius 0.5-3, centred in the paper arm's reachable annulus. Half of the queries are the paper's
PARK -> GOAL; the other half random start/goal pairs on the same elbow branch. Scenes where start
or goal collide are redrawn. Both variants of the Bezier planner plan each query; the global grid
planner (:class:`elastic.planners.global_planner.GlobalPlanner`, method "grid", complete at the
resolution) says
which queries are solvable at all. Every returned trajectory is certified by the planner itself
(``certify_path``). Writes ``<out-dir>/bench-success.md`` and ``.json``; exit status 0 after a
run, 2 for bad usage.

Example::

    python -m sim.bench.success --scenes 300 --seed 0
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

import numpy as np

from bezier.paper import ARM, GOAL, PARK
from bezier.planner import VARIANTS, BezierPlanner
from elastic.errors import InputError, PlanningError
from elastic.geometry.arm import PlanarArm
from elastic.geometry.scene import Circle, Polygon, Scene
from elastic.planners.global_planner import GlobalPlanner
from sim.bench.cli import command_line, publish
from sim.bench.report import machine_info, machine_line

PROG = "python -m sim.bench.success"
KINDS: tuple[str, ...] = ("park-goal", "random")
REFERENCE = "global-grid"  # the planner whose successes define "solvable"


def random_obstacle(rng: np.random.Generator, arm: PlanarArm) -> Circle | Polygon:
    """A circle or convex polygon (bounding radius 0.5-3) centred in the reachable annulus."""
    l1, l2 = (float(x) for x in arm.lengths)
    r = rng.uniform(abs(l1 - l2), l1 + l2)
    phi = rng.uniform(-np.pi, np.pi)
    center = r * np.array([np.cos(phi), np.sin(phi)])
    radius = rng.uniform(0.5, 3.0)
    if rng.random() < 0.3:
        count = int(rng.integers(3, 7))
        angles = np.sort(rng.uniform(0, 2 * np.pi, count))
        # Keep the vertices apart so the polygon is strictly convex.
        angles = angles[0] + np.cumsum(np.r_[0, np.maximum(np.diff(angles), 0.3)])
        if angles[-1] - angles[0] > 2 * np.pi - 0.3:
            angles = np.linspace(0, 2 * np.pi, count, endpoint=False) + angles[0]
        return Polygon(center + radius * np.stack((np.cos(angles), np.sin(angles)), axis=1))
    return Circle(center, radius)


def random_query(
    rng: np.random.Generator, arm: PlanarArm, paper_pair: bool
) -> tuple[np.ndarray, np.ndarray, Scene]:
    """A scene with 1-6 obstacles and a start/goal pair both collision-free, same elbow."""
    while True:
        scene = Scene(random_obstacle(rng, arm) for _ in range(int(rng.integers(1, 7))))
        if paper_pair:
            start, goal = np.array(PARK), np.array(GOAL)
        else:
            start = rng.uniform(-np.pi, np.pi, 2)
            goal = rng.uniform(-np.pi, np.pi, 2)
            sign = 1.0 if rng.random() < 0.5 else -1.0
            start[1], goal[1] = sign * abs(start[1]), sign * abs(goal[1])
        if np.all(scene.clearance(arm, np.stack((start, goal))) > 0):
            return start, goal, scene


def _attempt(
    name: str, planner: Any, query: tuple[np.ndarray, np.ndarray, Scene], stages: dict[str, int]
) -> tuple[bool, float]:
    """``(succeeded, seconds)`` of one plan; the improved variant's winning stage is counted."""
    start, goal, scene = query
    t0 = time.perf_counter()
    try:
        if name == "improved":
            stage = planner.plan_detailed(start, goal, scene).stage
            stages[stage] = stages.get(stage, 0) + 1
        else:
            planner.plan(start, goal, scene)
        ok = True
    except PlanningError:
        ok = False
    return ok, time.perf_counter() - t0


def _table(results: dict[str, dict[str, list[bool]]]) -> dict[str, Any]:
    """Per query kind and planner: successes, of how many, and among the solvable ones."""
    table: dict[str, Any] = {}
    for kind, by_name in results.items():
        solvable = np.array(by_name[REFERENCE], dtype=bool)
        table[kind] = {
            name: {
                "success": int(np.sum(oks)),
                "of": len(oks),
                "of_solvable": int(np.sum(np.array(oks, dtype=bool) & solvable)),
                "solvable": int(solvable.sum()),
            }
            for name, oks in by_name.items()
        }
    return table


def run(scenes: int, seed: int, resolution_deg: float) -> dict[str, Any]:
    """Plan ``scenes`` seeded queries with every planner; the JSON-ready results."""
    rng = np.random.default_rng(seed)
    planners: dict[str, Any] = {v: BezierPlanner(ARM, resolution_deg, v) for v in VARIANTS}
    planners[REFERENCE] = GlobalPlanner(ARM, resolution_deg, method="grid")
    results: dict[str, dict[str, list[bool]]] = {k: {n: [] for n in planners} for k in KINDS}
    times: dict[str, dict[str, list[float]]] = {k: {n: [] for n in planners} for k in KINDS}
    stages: dict[str, int] = {}
    for i in range(scenes):
        kind = KINDS[i % 2]
        query = random_query(rng, ARM, kind == "park-goal")
        for name, planner in planners.items():
            ok, seconds = _attempt(name, planner, query, stages)
            times[kind][name].append(seconds)
            results[kind][name].append(ok)
    return {
        "scenes": scenes,
        "seed": seed,
        "resolution_deg": resolution_deg,
        "reference": REFERENCE,
        "table": _table(results),
        "median_ms": {
            kind: {n: 1e3 * float(np.median(t)) if t else None for n, t in by_name.items()}
            for kind, by_name in times.items()
        },
        "improved_stages": stages,
        "machine": machine_info(),
    }


def report(res: dict[str, Any]) -> str:
    """The Markdown report: one row per query kind and planner."""
    lines = [
        f"# Planners' success rate ({res['scenes']} random scenes, seed {res['seed']}, "
        f"resolution {res['resolution_deg']:g} deg)",
        "",
        f"Command: `{res.get('command', PROG)}`",
        "",
        machine_line(res["machine"]),
        "",
        f"Reference for solvable: {res['reference']} (complete at the resolution).",
        "",
        "| queries | planner | success | rate | success among solvable | median ms |",
        "|---|---|---|---|---|---|",
    ]
    for kind, by_name in res["table"].items():
        for name, row in by_name.items():
            rate = row["success"] / max(row["of"], 1)
            ms = res["median_ms"][kind][name]
            lines.append(
                f"| {kind} | {name} | {row['success']}/{row['of']} | {rate:.1%} | "
                f"{row['of_solvable']}/{row['solvable']} | {'-' if ms is None else f'{ms:.2f}'} |"
            )
    lines += ["", f"Improved variant, winning stage counts: {res['improved_stages']}", ""]
    return "\n".join(lines)


def build_parser() -> argparse.ArgumentParser:
    """The command line (``--help`` shows every default)."""
    ap = argparse.ArgumentParser(prog=PROG, description=(__doc__ or "").split("\n\n")[0])
    ap.add_argument("--scenes", type=int, default=300, help="random queries (default 300)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the scene generator (default 0)")
    ap.add_argument(
        "--resolution", type=float, default=5.0, help="planning resolution, deg (default 5)"
    )
    ap.add_argument("--out-dir", type=Path, default=Path("logs"), help="report directory (logs)")
    return ap


def main(argv: list[str] | None = None) -> int:
    """The command-line program; returns the exit status (2 for bad usage, one line)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.scenes < 1 or args.seed < 0:
        parser.error(f"--scenes must be >= 1 and --seed >= 0, got {args.scenes}, {args.seed}")
    try:
        res = run(args.scenes, args.seed, args.resolution)
    except InputError as exc:  # the planners validate the resolution
        parser.error(str(exc))
    res["command"] = command_line(PROG, argv)
    publish(args.out_dir, "bench-success", report(res), res)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
