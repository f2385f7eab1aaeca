"""Success rate of the Bezier planner's variants on seeded random scenes.

``python -m bezier.success [--scenes 300] [--seed 0] [--resolution 5]``

Each scene holds 1-6 obstacles (circles, and convex polygons with probability 0.3 each) of
radius 0.5-3, centred in the paper arm's reachable annulus. Half of the queries are the paper's
PARK -> GOAL; the other half random start/goal pairs on the same elbow branch. Scenes where start
or goal collide are redrawn. Both variants plan each query; the global grid planner
(:class:`elastic.cspace.GlobalPlanner`, method "grid", complete at the resolution), when
available, says which queries are solvable at all. Every returned trajectory is certified by the
planner itself (``certify_path``). Writes ``logs/bezier-success.md`` and ``.json``.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path
from typing import Any

import numpy as np

from bezier.paper import ARM, GOAL, PARK
from bezier.planner import VARIANTS, BezierPlanner
from elastic.arm import PlanarArm
from elastic.errors import PlanningError
from elastic.scene import Circle, Polygon, Scene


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


def _global_planner(resolution_deg: float) -> Any | None:
    try:
        from elastic.cspace import GlobalPlanner
    except ImportError:
        return None
    return GlobalPlanner(ARM, resolution_deg, method="grid")


def run(scenes: int, seed: int, resolution_deg: float) -> dict[str, Any]:
    rng = np.random.default_rng(seed)
    planners: dict[str, Any] = {v: BezierPlanner(ARM, resolution_deg, v) for v in VARIANTS}
    reference = _global_planner(resolution_deg)
    if reference is not None:
        planners["global-grid"] = reference
    results: dict[str, dict[str, list]] = {
        kind: {name: [] for name in planners} for kind in ("park-goal", "random")
    }
    times: dict[str, dict[str, list[float]]] = {
        kind: {name: [] for name in planners} for kind in results
    }
    stages: dict[str, int] = {}
    for i in range(scenes):
        kind = "park-goal" if i % 2 == 0 else "random"
        start, goal, scene = random_query(rng, ARM, kind == "park-goal")
        for name, planner in planners.items():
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
            times[kind][name].append(time.perf_counter() - t0)
            results[kind][name].append(ok)
    table: dict[str, Any] = {}
    for kind, by_name in results.items():
        solvable = np.array(by_name.get("global-grid", [True] * len(by_name["paper"])))
        table[kind] = {
            name: {
                "success": int(np.sum(oks)),
                "of": len(oks),
                "of_solvable": int(np.sum(np.array(oks) & solvable)),
                "solvable": int(solvable.sum()),
            }
            for name, oks in by_name.items()
        }
    return {
        "scenes": scenes,
        "seed": seed,
        "resolution_deg": resolution_deg,
        "reference": "global-grid" if reference is not None else None,
        "table": table,
        "median_ms": {
            kind: {n: 1e3 * float(np.median(t)) for n, t in by_name.items()}
            for kind, by_name in times.items()
        },
        "improved_stages": stages,
        "machine": f"{platform.processor() or platform.machine()}, Python "
        f"{platform.python_version()}, numpy {np.__version__}",
    }


def report(res: dict[str, Any]) -> str:
    lines = [
        f"# Bezier planner success rate ({res['scenes']} random scenes, seed {res['seed']}, "
        f"resolution {res['resolution_deg']} deg)",
        "",
        f"Machine: {res['machine']}. Reference for solvable: {res['reference'] or 'none'}.",
        "",
        "| queries | planner | success | rate | success among solvable | median ms |",
        "|---|---|---|---|---|---|",
    ]
    for kind, by_name in res["table"].items():
        for name, row in by_name.items():
            rate = row["success"] / max(row["of"], 1)
            lines.append(
                f"| {kind} | {name} | {row['success']}/{row['of']} | {rate:.1%} | "
                f"{row['of_solvable']}/{row['solvable']} | {res['median_ms'][kind][name]:.2f} |"
            )
    lines += ["", f"Improved variant, winning stage counts: {res['improved_stages']}", ""]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", type=int, default=300)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--resolution", type=float, default=5.0, help="degrees")
    ap.add_argument("--out", type=Path, default=Path("logs"))
    args = ap.parse_args(argv)
    res = run(args.scenes, args.seed, args.resolution)
    text = report(res)
    print(text)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "bezier-success.md").write_text(text)
    (args.out / "bezier-success.json").write_text(json.dumps(res, indent=2))


if __name__ == "__main__":
    main()
